// End-to-end file transform: `vqm transform IN OUT` on a packed .f32 file in the page cache
// (the built vqm binary, started as a child per iteration, so the figure includes process start
// and device open as a user sees them), beside two copy rooflines of the same file in the same
// run: a read()+write() loop in 4 MiB blocks and copy_file_range (what cp does; sendfile where
// it is refused). Bytes = bytes read + bytes written; items = points. The vqm rows also carry the
// summary's time split (read_s, transform_s, write_s: busy seconds of each pipeline stage) and
// the command's own wall time (vqm_s).
//
//   vqm_bench_transform [--vqm_points=N] --benchmark_repetitions=3
//
// The input (N points, default 64 Mi = 768 MiB) is generated once in /tmp outside the timed
// loop and read once so it sits in the page cache; each output goes to /tmp and is removed after
// its iteration, outside the timing.
#include <fcntl.h>
#include <spawn.h>
#include <sys/sendfile.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <benchmark/benchmark.h>

#ifndef VQM_CLI_PATH
#error "VQM_CLI_PATH must name the vqm binary (bench/transform.cmake)"
#endif

extern char** environ;

namespace {

std::uint64_t gPoints = std::uint64_t(64) << 20;
std::string gIn;

std::uint64_t fileBytes() {
    return gPoints * 12;
}

std::string outPath(const char* tag) {
    return "/tmp/vqm_bench_transform_out_" + std::to_string(::getpid()) + "_" + tag + ".f32";
}

[[noreturn]] void die(const std::string& what) {
    std::fprintf(stderr, "vqm_bench_transform: %s: %s\n", what.c_str(), std::strerror(errno));
    std::exit(1);
}

void writeAllFd(int fd, const char* p, std::size_t n, const std::string& name) {
    while (n != 0) {
        const ssize_t w = ::write(fd, p, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) die("write " + name);
        p += w;
        n -= static_cast<std::size_t>(w);
    }
}

// Generates the input once (uniform in a 200 m cube, 4 MiB at a time), flushes it to disk, and
// reads it back once so that it is in the page cache, clean, for every row.
void prepareInput() {
    gIn = "/tmp/vqm_bench_transform_in_" + std::to_string(::getpid()) + ".f32";
    const int fd = ::open(gIn.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) die("create " + gIn);
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> d(-100.0f, 100.0f);
    std::vector<float> block((std::size_t(4) << 20) / sizeof(float));
    for (std::uint64_t left = 3 * gPoints; left != 0;) {
        const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, block.size()));
        for (std::size_t i = 0; i < n; ++i) block[i] = d(rng);
        writeAllFd(fd, reinterpret_cast<const char*>(block.data()), n * sizeof(float), gIn);
        left -= n;
    }
    // Clean, not dirty: its writeback must not run during the timed rows.
    if (::fsync(fd) != 0) die("fsync " + gIn);
    ::close(fd);
    const int r = ::open(gIn.c_str(), O_RDONLY | O_CLOEXEC);
    std::vector<char> buf(std::size_t(4) << 20);
    while (::read(r, buf.data(), buf.size()) > 0) {
    }
    ::close(r);
}

void setCounters(benchmark::State& state) {
    const auto iters = static_cast<std::int64_t>(state.iterations());
    state.SetBytesProcessed(iters * static_cast<std::int64_t>(2 * fileBytes()));
    state.SetItemsProcessed(iters * static_cast<std::int64_t>(gPoints));
}

// One untimed warm-up run per row, before its first repetition: the first write into a fresh
// file after another row's is slower (page allocation, the child's first device open).
bool firstRepetition(const std::string& row) {
    static std::set<std::string> warmed;
    return warmed.insert(row).second;
}

// Removes the output outside the timing (freeing its page-cache pages costs time too).
void removeUntimed(benchmark::State& state, const std::string& out) {
    state.PauseTiming();
    ::unlink(out.c_str());
    state.ResumeTiming();
}

// Times `body(in, out)` copying gIn to `out`, a file it opens and closes around each call; the
// first repetition copies once untimed to warm the page cache and the file system.
template <typename Body>
void timeCopies(benchmark::State& state, const std::string& out, Body body) {
    auto copy = [&] {
        const int in = ::open(gIn.c_str(), O_RDONLY | O_CLOEXEC);
        const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (in < 0 || o < 0) die("open");
        body(in, o);
        ::close(in);
        if (::close(o) != 0) die("close " + out);
    };
    if (firstRepetition(out)) {
        copy();
        ::unlink(out.c_str());
    }
    for (auto _ : state) {
        copy();
        removeUntimed(state, out);
    }
}

// The copy roofline: read() + write() of the same file in 4 MiB blocks.
void BM_CopyReadWrite4MiB(benchmark::State& state) {
    const std::string out = outPath("rw");
    std::vector<char> buf(std::size_t(4) << 20);
    timeCopies(state, out, [&](int in, int o) {
        for (ssize_t n; (n = ::read(in, buf.data(), buf.size())) != 0;) {
            if (n < 0 && errno == EINTR) continue;
            if (n < 0) die("read " + gIn);
            writeAllFd(o, buf.data(), static_cast<std::size_t>(n), out);
        }
    });
    setCounters(state);
}

// The cp roofline: copy_file_range (GNU cp's path on Linux), sendfile where it is refused.
void BM_CopyFileRange(benchmark::State& state) {
    const std::string out = outPath("cfr");
    bool usedSendfile = false;
    timeCopies(state, out, [&](int in, int o) {
        for (std::uint64_t left = fileBytes(); left != 0;) {
            const std::size_t want =
                static_cast<std::size_t>(std::min<std::uint64_t>(left, std::size_t(1) << 30));
            ssize_t n = usedSendfile ? -1 : ::copy_file_range(in, nullptr, o, nullptr, want, 0);
            if (n < 0 && (usedSendfile || errno == EXDEV || errno == ENOSYS || errno == EINVAL ||
                          errno == EOPNOTSUPP)) {
                usedSendfile = true;
                n = ::sendfile(o, in, nullptr, want);
            }
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) die("copy " + gIn);
            left -= static_cast<std::uint64_t>(n);
        }
    });
    state.SetLabel(usedSendfile ? "sendfile" : "copy_file_range");
    setCounters(state);
}

// Runs the built vqm; returns its standard error (the summary line).
std::string runVqm(const std::vector<std::string>& args) {
    int pipeFd[2];
    if (::pipe2(pipeFd, O_CLOEXEC) != 0) die("pipe");
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, pipeFd[1], 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(VQM_CLI_PATH));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_t pid = 0;
    const int rc = ::posix_spawn(&pid, VQM_CLI_PATH, &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(pipeFd[1]);
    if (rc != 0) {
        errno = rc;
        die(std::string("spawn ") + VQM_CLI_PATH);
    }
    std::string err;
    char buf[4096];
    for (ssize_t n; (n = ::read(pipeFd[0], buf, sizeof buf)) != 0;) {
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) break;
        err.append(buf, static_cast<std::size_t>(n));
    }
    ::close(pipeFd[0]);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::fprintf(stderr, "vqm_bench_transform: vqm failed:\n%s", err.c_str());
        std::exit(1);
    }
    return err;
}

struct Split {
    double wall = 0, read = 0, transform = 0, write = 0;
};

// "... N points (0 NaN), W s, ... precision (read R s, transform T s, write W s)".
bool parseSummary(const std::string& err, Split& s) {
    const std::size_t at = err.find(" NaN), ");
    const std::size_t split = err.find(" precision (read ");
    return at != std::string::npos && split != std::string::npos &&
           std::sscanf(err.c_str() + at, " NaN), %lf s,", &s.wall) == 1 &&
           std::sscanf(err.c_str() + split, " precision (read %lf s, transform %lf s, write %lf s)",
                       &s.read, &s.transform, &s.write) == 3;
}

// vqm transform end to end; a rotation and a translation, float precision (.f32 to .f32 keeps
// floats from the read to the write).
void BM_VqmTransform(benchmark::State& state, const char* device) {
    const std::string out = outPath(device);
    const std::vector<std::string> args{"transform", gIn,           out,
                                        "--device",  device,        "--rotate",
                                        "0,0,1,30",  "--translate", "100.5,-200.25,3"};
    Split sum;
    std::string engine;
    if (firstRepetition(out)) {
        (void)runVqm(args);
        ::unlink(out.c_str());
    }
    for (auto _ : state) {
        const std::string err = runVqm(args);
        state.PauseTiming();
        Split s;
        if (!parseSummary(err, s)) {
            state.SkipWithError(("no time split in the summary: " + err).c_str());
            break;
        }
        sum.wall += s.wall;
        sum.read += s.read;
        sum.transform += s.transform;
        sum.write += s.write;
        // The engine's name: the field after "million points/s, ".
        const std::size_t e = err.find("million points/s, ");
        if (e != std::string::npos) {
            const std::size_t from = e + 18;
            engine = err.substr(from, err.find(", float precision", from) - from);
        }
        ::unlink(out.c_str());
        state.ResumeTiming();
    }
    using C = benchmark::Counter;
    state.counters["vqm_s"] = C(sum.wall, C::kAvgIterations);
    state.counters["read_s"] = C(sum.read, C::kAvgIterations);
    state.counters["transform_s"] = C(sum.transform, C::kAvgIterations);
    state.counters["write_s"] = C(sum.write, C::kAvgIterations);
    state.SetLabel(engine);
    setCounters(state);
}

}  // namespace

int main(int argc, char** argv) {
    // --vqm_points=N (or --vqm_points N): taken out before Google Benchmark sees the arguments.
    std::vector<char*> rest;
    for (int i = 0; i < argc; ++i) {
        const std::string_view a = argv[i];
        std::string_view v;
        if (a.rfind("--vqm_points=", 0) == 0) {
            v = a.substr(13);
        } else if (a == "--vqm_points" && i + 1 < argc) {
            v = argv[++i];
        } else {
            rest.push_back(argv[i]);
            continue;
        }
        char* end = nullptr;
        const unsigned long long n = std::strtoull(std::string(v).c_str(), &end, 10);
        if (n == 0 || *end != '\0') {
            std::fprintf(stderr, "vqm_bench_transform: --vqm_points needs a positive count\n");
            return 2;
        }
        gPoints = n;
    }
    int n = static_cast<int>(rest.size());
    rest.push_back(nullptr);
    benchmark::Initialize(&n, rest.data());
    if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 2;

    prepareInput();
    benchmark::AddCustomContext("vqm_points", std::to_string(gPoints));
    benchmark::AddCustomContext("file_bytes", std::to_string(fileBytes()));
    // One iteration is a whole file (0.2 to several seconds): one per repetition, after one
    // untimed warm-up run per row (firstRepetition).
    benchmark::RegisterBenchmark("BM_CopyReadWrite4MiB", BM_CopyReadWrite4MiB)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
    benchmark::RegisterBenchmark("BM_CopyFileRange", BM_CopyFileRange)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
    benchmark::RegisterBenchmark("BM_VqmTransform/cpu", BM_VqmTransform, "cpu")
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
#if VQM_BENCH_TRANSFORM_GPU
    benchmark::RegisterBenchmark("BM_VqmTransform/gpu", BM_VqmTransform, "gpu")
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
#endif
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    ::unlink(gIn.c_str());
    return 0;
}
