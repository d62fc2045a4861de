// vqm transform: a point file through a PointEngine into a new file (transform_command.hpp).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "engines.hpp"
#include "option_table.hpp"
#include "transform_command.hpp"
#include "vqm/io/las_transform.hpp"

namespace vqm::cli {
namespace {

using Clock = std::chrono::steady_clock;
using PrecisionMode = TransformFileOptions::PrecisionMode;

volatile std::sig_atomic_t gSignal = 0;
extern "C" void onSignal(int sig) {
    gSignal = sig;
}

bool parseCount(std::string_view s, std::uint64_t& v) {
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    return ec == std::errc() && p == s.data() + s.size() && !s.empty();
}

// Restores the previous SIGINT/SIGTERM handlers when the command ends (tests run it in
// process).
class SignalGuard {
  public:
    SignalGuard() {
        gSignal = 0;
        struct sigaction sa {};
        sa.sa_handler = onSignal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, &oldInt_);
        sigaction(SIGTERM, &sa, &oldTerm_);
    }
    ~SignalGuard() {
        sigaction(SIGINT, &oldInt_, nullptr);
        sigaction(SIGTERM, &oldTerm_, nullptr);
    }
    SignalGuard(const SignalGuard&) = delete;
    SignalGuard& operator=(const SignalGuard&) = delete;

  private:
    struct sigaction oldInt_ {
    }, oldTerm_{};
};

// The temporary output beside OUT, removed unless committed.
class TempOutput {
  public:
    ~TempOutput() {
        if (fd_ >= 0) ::close(fd_);
        if (!path_.empty()) ::unlink(path_.c_str());
    }
    Status create(const std::string& out) {
        const std::size_t slash = out.rfind('/');
        const std::string dir = slash == std::string::npos ? "." : out.substr(0, slash + 1);
        const std::string base = slash == std::string::npos ? out : out.substr(slash + 1);
        std::string tmpl = (slash == std::string::npos ? "" : dir) + "." + base + ".vqm-XXXXXX";
        fd_ = ::mkstemp(tmpl.data());
        if (fd_ < 0)
            return makeError(Errc::io,
                             "cannot create the output in " + dir + ": " + std::strerror(errno));
        path_ = tmpl;
        const mode_t mask = ::umask(0);
        ::umask(mask);
        (void)::fchmod(fd_, 0666 & ~mask);
        return {};
    }
    int fd() const { return fd_; }
    const std::string& path() const { return path_; }
    Status commit(const std::string& out) {
        const int fd = fd_;
        fd_ = -1;
        if (::close(fd) != 0)
            return makeError(Errc::io, out + ": write failed: " + std::strerror(errno));
        if (::rename(path_.c_str(), out.c_str()) != 0)
            return makeError(Errc::io, out + ": rename failed: " + std::strerror(errno));
        path_.clear();
        return {};
    }

  private:
    int fd_ = -1;
    std::string path_;
};

struct Slot {
    io::PointBatch batch;
    std::vector<double> original;  // --verify: the input coordinates
    std::vector<float> f;          // float precision: the coordinates the engine transforms
    std::uint64_t first = 0;       // index of the batch's first point in the output
    bool last = false;
};

// A queue of slot pointers; at most the pool's size is ever in it. close() wakes every waiter.
class SlotQueue {
  public:
    void push(Slot* s) {
        {
            std::lock_guard<std::mutex> l(m_);
            q_.push_back(s);
        }
        cv_.notify_one();
    }
    Slot* pop() {
        std::unique_lock<std::mutex> l(m_);
        cv_.wait(l, [&] { return closed_ || !q_.empty(); });
        if (q_.empty()) return nullptr;
        Slot* s = q_.front();
        q_.pop_front();
        return s;
    }
    void close() {
        {
            std::lock_guard<std::mutex> l(m_);
            closed_ = true;
        }
        cv_.notify_all();
    }

  private:
    std::mutex m_;
    std::condition_variable cv_;
    std::deque<Slot*> q_;
    bool closed_ = false;
};

class Failure {
  public:
    void set(Error e) {
        std::lock_guard<std::mutex> l(m_);
        if (!error_) error_ = std::move(e);
        failed_ = true;
    }
    bool failed() const { return failed_.load(); }
    std::optional<Error> get() {
        std::lock_guard<std::mutex> l(m_);
        return error_;
    }

  private:
    std::mutex m_;
    std::optional<Error> error_;
    std::atomic<bool> failed_{false};
};

Error interrupted() {
    return makeError(Errc::io, std::string("interrupted by ") +
                                   (gSignal == SIGINT ? "SIGINT" : "SIGTERM") +
                                   ": no output written");
}

struct Verification {
    double maxAbs = 0.0, worstRatio = 0.0;
    std::uint64_t points = 0, beyond = 0, firstBeyond = 0;
};

class Progress {
  public:
    Progress(int fd, bool on, std::optional<std::uint64_t> total)
        : fd_(fd), on_(on && ::isatty(fd) == 1), total_(total), start_(Clock::now()) {}
    void update(std::uint64_t done) {
        if (!on_) return;
        const auto now = Clock::now();
        if (now - last_ < std::chrono::milliseconds(100)) return;
        last_ = now;
        const double s = std::chrono::duration<double>(now - start_).count();
        const double rate = s > 0 ? double(done) / s : 0.0;
        char buf[200];
        if (total_ && *total_ > 0) {
            const double left = rate > 0 ? double(*total_ - std::min(done, *total_)) / rate : 0.0;
            std::snprintf(
                buf, sizeof buf,
                "\rvqm: %.1f / %.1f M points (%3.0f%%), %.1f M points/s, %.0f s left\033[K",
                double(done) / 1e6, double(*total_) / 1e6, 100.0 * double(done) / double(*total_),
                rate / 1e6, left);
        } else {
            std::snprintf(buf, sizeof buf, "\rvqm: %.1f M points, %.1f M points/s\033[K",
                          double(done) / 1e6, rate / 1e6);
        }
        shown_ = true;
        (void)!::write(fd_, buf, std::strlen(buf));
    }
    void clear() {
        if (shown_) (void)!::write(fd_, "\r\033[K", 4);
        shown_ = false;
    }

  private:
    int fd_;
    bool on_;
    std::optional<std::uint64_t> total_;
    Clock::time_point start_, last_{};
    bool shown_ = false;
};

// Busy time of each pipeline stage, measured on its own thread around its work only (waits on
// the queues excluded): where the time goes. The stages overlap, so the sum may exceed the wall
// time; the largest of the three bounds the wall time from below. transform includes the NaN
// count, the normals and --verify (all on the engine's thread).
struct StageTimes {
    double read = 0.0, transform = 0.0, write = 0.0;
};

double secondsSince(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct RunResult {
    std::uint64_t points = 0, nan = 0;
    Verification verification;
    std::uint64_t stride = 1;
    StageTimes times;
};

// Normals in double by R M^-T, renormalised.
void transformNormals(std::vector<double>& nn, const Mat3<double>& normalMatrix) {
    for (std::size_t i = 0; i < nn.size(); i += 3) {
        Vec3<double> v = normalMatrix * Vec3<double>(nn[i], nn[i + 1], nn[i + 2]);
        const double len = glm::length(v);
        if (len > 0.0 && std::isfinite(len)) v /= len;
        nn[i] = v.x;
        nn[i + 1] = v.y;
        nn[i + 2] = v.z;
    }
}

// --verify on one batch: every point whose index in the output is a multiple of the stride,
// against the chain in double. `coord(j)` is the j-th transformed coordinate.
template <class Coord>
void verifySlot(const Slot& s, const Coord& coord, PointEngine& engine, const ResolvedChain& chain,
                Precision precision, std::uint64_t stride, Verification& v) {
    const std::size_t n = s.batch.size();
    const std::uint64_t firstSampled = (s.first + stride - 1) / stride * stride;
    for (std::uint64_t g = firstSampled; g < s.first + n; g += stride) {
        const std::size_t i = static_cast<std::size_t>(g - s.first);
        const Vec3<double> in(s.original[3 * i], s.original[3 * i + 1], s.original[3 * i + 2]);
        const Vec3<double> ref = chain.transform * in;
        const double bound = engine.errorBound(chain, precision, in);
        ++v.points;
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(ref[k])) continue;
            const double got = coord(3 * i + static_cast<std::size_t>(k));
            const double d = std::isfinite(got) ? std::abs(got - ref[k])
                                                : std::numeric_limits<double>::infinity();
            v.maxAbs = std::max(v.maxAbs, d);
            v.worstRatio = std::max(v.worstRatio, bound > 0 ? d / bound : (d > 0 ? HUGE_VAL : 0.0));
            if (!(d <= bound)) {
                if (v.beyond == 0) v.firstBeyond = g;
                ++v.beyond;
            }
        }
    }
}

// The coordinates of one batch through the engine: the .f32 floats as they are, doubles in
// float precision through a float copy, or doubles.
Status transformCoordinates(Slot& s, PointEngine& engine, const ResolvedChain& chain,
                            Precision precision) {
    auto& xyz = s.batch.xyz;
    if (xyz.empty()) return engine.transformBatch(chain, std::span<float>(s.batch.xyzFloat));
    if (precision != Precision::float32)
        return engine.transformBatch(chain, std::span<double>(xyz));
    s.f.resize(xyz.size());
    for (std::size_t i = 0; i < xyz.size(); ++i) s.f[i] = static_cast<float>(xyz[i]);
    if (auto st = engine.transformBatch(chain, std::span<float>(s.f)); !st) return st;
    for (std::size_t i = 0; i < xyz.size(); ++i) xyz[i] = static_cast<double>(s.f[i]);
    return {};
}

// The transform of one batch on the calling thread: the NaN count, coordinates by the engine,
// normals in double by R M^-T (renormalised), then --verify.
Status transformSlot(Slot& s, PointEngine& engine, const ResolvedChain& chain, Precision precision,
                     const std::optional<Mat3<double>>& normalMatrix, bool verify,
                     std::uint64_t stride, RunResult& r) {
    const std::size_t n = s.batch.size();
    if (n == 0) return {};  // the end of a file whose size is a multiple of the chunk
    const bool floats = s.batch.xyz.empty();  // the .f32 fast path: the batch holds floats only
    auto coord = [&](std::size_t j) {
        return floats ? static_cast<double>(s.batch.xyzFloat[j]) : s.batch.xyz[j];
    };
    for (std::size_t i = 0; i < n; ++i)
        if (std::isnan(coord(3 * i)) || std::isnan(coord(3 * i + 1)) ||
            std::isnan(coord(3 * i + 2)))
            ++r.nan;
    if (verify) {
        s.original.resize(3 * n);
        for (std::size_t j = 0; j < 3 * n; ++j) s.original[j] = coord(j);
    }
    if (auto st = transformCoordinates(s, engine, chain, precision); !st) return st;
    if (normalMatrix && !s.batch.normals.empty()) transformNormals(s.batch.normals, *normalMatrix);
    if (verify) verifySlot(s, coord, engine, chain, precision, stride, r.verification);
    return {};
}

// Copies (or, with write false, skips) every record of element e.
Status copyElement(io::PointReader& reader, io::PointWriter* writer, std::size_t e) {
    std::vector<unsigned char> buf;
    while (true) {
        if (gSignal != 0) return interrupted();
        buf.clear();
        std::size_t got = 0;
        if (auto s = reader.readRecords(e, buf, 65536, got); !s) return s;
        if (got == 0) return {};
        if (writer != nullptr)
            if (auto s = writer->writeRecords(e, buf, got); !s) return s;
    }
}

// The queues and the failure shared by the three stages of the pipeline. fail() records the
// first error and wakes every stage.
struct PipelineState {
    std::vector<Slot> slots = std::vector<Slot>(3);
    SlotQueue freeQ, readQ, writeQ;
    Failure failure;
    void fail(Error e) {
        failure.set(std::move(e));
        freeQ.close();
        readQ.close();
        writeQ.close();
    }
};

// The reader stage: fills free slots with up to `batch` points until `toRead` are read or the
// input ends. Its busy time goes to `seconds`.
void readStage(PipelineState& p, io::PointReader& reader, std::size_t batch, std::uint64_t toRead,
               double& seconds) {
    std::uint64_t next = 0;
    while (true) {
        Slot* s = p.freeQ.pop();
        if (s == nullptr) return;
        if (gSignal != 0) return p.fail(interrupted());
        const std::size_t want =
            static_cast<std::size_t>(std::min<std::uint64_t>(batch, toRead - next));
        const auto t0 = Clock::now();
        const auto st = reader.read(s->batch, want);
        seconds += secondsSince(t0);
        if (!st) return p.fail(st.error());
        s->first = next;
        next += s->batch.size();
        s->last = s->batch.end || next == toRead;
        p.readQ.push(s);
        if (s->last) return;
    }
}

// The writer stage: drains transformed slots back to the free queue.
void writeStage(PipelineState& p, io::PointWriter& writer, bool textFloat, double& seconds) {
    while (true) {
        Slot* s = p.writeQ.pop();
        if (s == nullptr) return;
        if (gSignal != 0) return p.fail(interrupted());
        const auto t0 = Clock::now();
        const auto st = writer.write(s->batch, textFloat);
        seconds += secondsSince(t0);
        if (!st) return p.fail(st.error());
        const bool last = s->last;
        p.freeQ.push(s);
        if (last) return;
    }
}

// The three-stage pipeline over the vertices: the reader and the writer on their own threads,
// the engine on the calling thread.
Status runPipeline(const TransformFileOptions& o, io::PointReader& reader, io::PointWriter& writer,
                   PointEngine& engine, const ResolvedChain& chain, Precision precision,
                   const std::optional<Mat3<double>>& normalMatrix, std::uint64_t toRead,
                   Progress& progress, RunResult& r) {
    PipelineState p;
    for (auto& s : p.slots) p.freeQ.push(&s);
    double readSeconds = 0.0, writeSeconds = 0.0;  // each written by its own thread only
    std::thread readerThread(readStage, std::ref(p), std::ref(reader),
                             std::max<std::size_t>(o.batchPoints, 1), toRead,
                             std::ref(readSeconds));
    std::thread writerThread(writeStage, std::ref(p), std::ref(writer),
                             precision == Precision::float32, std::ref(writeSeconds));
    while (true) {
        Slot* s = p.readQ.pop();
        if (s == nullptr || p.failure.failed()) break;
        if (gSignal != 0) {
            p.fail(interrupted());
            break;
        }
        const auto t0 = Clock::now();
        const auto st =
            transformSlot(*s, engine, chain, precision, normalMatrix, o.verify, r.stride, r);
        r.times.transform += secondsSince(t0);
        if (!st) {
            p.fail(
                makeError(st.error().code, std::string(engine.name()) + ": " + st.error().message));
            break;
        }
        r.points += s->batch.size();
        progress.update(r.points);
        const bool last = s->last;
        p.writeQ.push(s);
        if (last) break;
    }
    readerThread.join();
    writerThread.join();
    r.times.read += readSeconds;
    r.times.write += writeSeconds;
    if (auto e = p.failure.get()) return *e;
    if (gSignal != 0) return interrupted();
    return {};
}

std::string figure(const char* fmt, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, fmt, v);
    return buf;
}

constexpr std::string_view kTransformIntro =
    R"(Usage: vqm transform IN OUT [TRANSFORM] [--device D] [--precision auto|float|double]
                     [--verify] [--quiet] [--in-format F] [--out-format F] [--points FIRST:COUNT]

Transforms the points of the file IN into the new file OUT, streamed in chunks of 524288 points
(a reader, the device and a writer work on three chunks at once: memory stays near 100 MiB
whatever the file's size), and keeps every other attribute.

TRANSFORM: the transform options of vqm apply (--translate, --rotate, --quat, --scale, --matrix,
--then, --invert; see vqm apply --help).

Formats, by extension or by --in-format/--out-format (ply, ply-ascii, ply-binary,
ply-binary-be, xyz, f32, f64, las, pcd, pcd-ascii, pcd-binary, pcd-binary-compressed):
  .ply        ascii, binary_little_endian or binary_big_endian; x y z float or double; nx ny nz
              transformed as normals (by R M^-T, renormalised, in double); every other vertex
              property (lists too), the other elements (faces) and the comments kept as they
              are. Written in IN's encoding unless --out-format says another.
  .xyz .txt .pts  text, "x y z" and any further columns (kept verbatim); '#' and blank lines
              are skipped
  .f32 .f64   packed float32 / float64 x y z
  .las        LAS 1.0 to 1.4, point formats 0 to 10: X Y Z decoded in double, transformed,
              encoded with IN's scale (and offset, unless a coordinate would overflow int32:
              then a new offset, said in the summary); every other byte of every record, every
              VLR and EVLR kept; bounds and counts set. A coordinate system record is kept as it
              is (the summary says the points may no longer match it). LAZ is refused.
  .pcd        PCD v0.7 and v.5, DATA ascii, binary or binary_compressed (written in IN's
              unless --out-format says another): every field and header line (VIEWPOINT,
              WIDTH x HEIGHT) kept; normal_x normal_y normal_z transformed as normals.
              binary_compressed is held in memory whole (one LZF block, stored by field).
LAS and PCD are written from their own format only. A conversion that would drop data (a PLY
with faces or colours to .f32) is refused.

Options:
)";

constexpr std::string_view kTransformOutro = R"(
Safety: OUT is written to a temporary file beside it and renamed into place only when
complete; on an error, SIGINT or SIGTERM nothing is left. OUT naming IN is refused.
NaN coordinates pass through and are counted in the summary.

Exit status: 0 success; 1 bad data (truncated file, counts that disagree with the data, a bad
number or type), an I/O error (unwritable directory, full disk), an interruption, or --verify
beyond the bound; 2 bad usage (options, OUT = IN, a conversion that loses data).
)";

Status setPrecisionMode(TransformFileOptions& o, std::string_view v) {
    static constexpr std::pair<std::string_view, PrecisionMode> kWords[] = {
        {"auto", PrecisionMode::automatic},
        {"float", PrecisionMode::float32},
        {"double", PrecisionMode::float64}};
    return setChoice(o.precision, "--precision", v, kWords, "auto, float or double");
}

// --in-format and --out-format: a bad name is reported before a second one.
Status setFormat(std::optional<io::FileSpec>& slot, std::string_view name, std::string_view v) {
    auto spec = io::specFromName(v);
    if (!spec) return usage(std::string(name) + ": " + spec.error().message);
    if (slot) return usage(std::string(name) + " given twice");
    slot = *spec;
    return {};
}

Status setPoints(TransformFileOptions& o, std::string_view v) {
    const std::size_t colon = v.find(':');
    std::uint64_t first = 0, count = 0;
    if (colon == std::string_view::npos || !parseCount(v.substr(0, colon), first) ||
        !parseCount(v.substr(colon + 1), count))
        return usage("--points: '" + printable(v) + "' is not FIRST:COUNT");
    o.first = first;
    o.count = count;
    return {};
}

// The options of vqm transform besides the chain; --help lists them at column 14.
constexpr OptionRow<TransformFileOptions> kTransformOptions[] = {
    {option(
         "--precision", "auto|float|double", "auto",
         "auto: double when IN or OUT stores doubles, else float.\n"
         "float: per coordinate |error| <= 16 * 2^-23 (|v|_inf + ||M||_F |r|_2).\n"
         "double: on the CPU <= 16 * 2^-52 (|v|_inf + ||M||_F |r|_2); on a Vulkan device each\n"
         "chunk is moved to a local origin o (the centre of its bounding box) in double, the GPU\n"
         "transforms the float offsets r - o, T(o) is added back in double, and the bound gains\n"
         "16 * 2^-23 ||M||_F |r - o|_2: under 1 mm at any distance from 0 for chunks within\n"
         "300 m of their centre under a rotation (||M||_F = sqrt 3).")
         .withContinuation(6),
     setPrecisionMode},
    {option("--verify", "", "",
            "recompute every point (above 10 million points a uniform sample of about 10\n"
            "million: every k-th) in double on the CPU; the summary gives the largest error and\n"
            "vqm exits 1 when one exceeds the bound of the mode"),
     setFlag<TransformFileOptions, &TransformFileOptions::verify>},
    {option("--quiet", "", "",
            "no progress bar (drawn on standard error when it is a terminal) and no summary"),
     setFlag<TransformFileOptions, &TransformFileOptions::quiet>},
    {option("--points", "FIRST:COUNT", "",
            "transform points FIRST .. FIRST+COUNT-1 only and write only them (a\n"
            "shard; a PLY shard keeps only its vertex element; not for LAS or PCD)"),
     setPoints},
    {formOptionSpec(),
     [](TransformFileOptions& o, std::string_view v) { return setEngineForm(o.engine, v); }},
    {deviceOptionSpec("as for vqm apply (auto, cpu, gpu, INDEX, NAME)"),
     [](TransformFileOptions& o, std::string_view v) { return setDeviceChoice(o.device, v); }},
    {option("--in-format", "F", "", "").withRepeat(Repeat::allowed).asHidden(),
     [](TransformFileOptions& o, std::string_view v) {
         return setFormat(o.inFormat, "--in-format", v);
     }},
    {option("--out-format", "F", "", "").withRepeat(Repeat::allowed).asHidden(),
     [](TransformFileOptions& o, std::string_view v) {
         return setFormat(o.outFormat, "--out-format", v);
     }},
};

CommandSyntax transformSyntax() {
    CommandSyntax syntax;
    syntax.command = "transform";
    syntax.unknownOption = "transform: unknown option '%s' (see vqm transform --help)";
    return syntax;
}

}  // namespace

Result<TransformFileOptions> parseTransformFileOptions(std::span<const std::string_view> args) {
    TransformFileOptions o;
    const auto twoFiles = [](const ParsedCommandLine& parsed) -> Status {
        if (parsed.positional.size() == 2) return {};
        return usage(
            "transform needs IN and OUT (usage: vqm transform IN OUT [TRANSFORM]; see vqm "
            "transform --help)");
    };
    auto parsed =
        parseOptionsWithChain(transformSyntax(), kTransformOptions, args, o, o.chain, twoFiles);
    if (!parsed) return parsed.error();
    o.help = parsed->help;
    if (o.help) return o;
    o.in = std::string(parsed->positional[0]);
    o.out = std::string(parsed->positional[1]);
    return o;
}

namespace {

// A step that failed: its error line and the exit code.
struct Failed {
    Error error;
    ExitCode code = ExitCode::failure;
};

struct FdCloser {
    int fd = -1;
    ~FdCloser() {
        if (fd >= 0) ::close(fd);
    }
};

// IN opened and its reader made; OUT's format known.
struct Input {
    io::FileSpec outSpec;
    FdCloser fd;
    std::unique_ptr<io::PointReader> reader;
};

// Formats first (a bad name is found before anything is opened), OUT naming IN refused, then IN.
std::optional<Failed> openInput(const TransformFileOptions& o, Input& in) {
    auto inSpec = o.inFormat ? Result<io::FileSpec>(*o.inFormat) : io::specFromPath(o.in);
    if (!inSpec) return Failed{inSpec.error()};
    auto outSpec = o.outFormat ? Result<io::FileSpec>(*o.outFormat) : io::specFromPath(o.out);
    if (!outSpec) return Failed{outSpec.error()};
    in.outSpec = *outSpec;
    if (o.in == o.out)
        return Failed{usage(o.out + ": OUT is the input file; write to a new file"),
                      ExitCode::usage};
    in.fd.fd = ::open(o.in.c_str(), O_RDONLY | O_CLOEXEC);
    if (in.fd.fd < 0) return Failed{makeError(Errc::io, o.in + ": " + std::strerror(errno))};
    struct stat inSt {
    }, outSt{};
    if (::fstat(in.fd.fd, &inSt) == 0 && ::stat(o.out.c_str(), &outSt) == 0 &&
        inSt.st_dev == outSt.st_dev && inSt.st_ino == outSt.st_ino)
        return Failed{usage(o.out + ": OUT is the input file (the same file by another name); "
                                    "write to a new file"),
                      ExitCode::usage};
    if (S_ISDIR(inSt.st_mode)) return Failed{makeError(Errc::io, o.in + ": is a directory")};
    auto reader = io::openPointReader(in.fd.fd, o.in, *inSpec);
    if (!reader) return Failed{reader.error()};
    in.reader = std::move(*reader);
    return std::nullopt;
}

// What the run will do, decided before the device is opened.
struct OutputPlan {
    bool shard = false;  // --points
    std::uint64_t toRead = std::numeric_limits<std::uint64_t>::max();
    io::PointLayout layout;
    Precision precision = Precision::float32;
    ResolvedChain chain;
    std::vector<std::string> notes;  // for the summary (LAS)
    std::optional<Mat3<double>> normalMatrix;
};

// The range of points to transform, and OUT's layout for it.
std::optional<Failed> planRange(const TransformFileOptions& o, const io::PointLayout& inLayout,
                                const io::FileSpec& outSpec, OutputPlan& plan) {
    plan.shard = o.first.has_value();
    std::optional<std::uint64_t> outCount = inLayout.count;
    if (plan.shard) {
        plan.toRead = *o.count;
        if (inLayout.count) {
            const std::uint64_t first = std::min(*o.first, *inLayout.count);
            plan.toRead = std::min(*o.count, *inLayout.count - first);
        }
        outCount = inLayout.count ? std::optional<std::uint64_t>(plan.toRead) : std::nullopt;
    } else if (inLayout.count) {
        plan.toRead = *inLayout.count;
    }
    auto outLayout = io::outputLayout(inLayout, outSpec, outCount, plan.shard);
    if (!outLayout)
        return Failed{makeError(Errc::unsupported, o.out + ": " + outLayout.error().message),
                      ExitCode::usage};
    plan.layout = std::move(*outLayout);
    return std::nullopt;
}

// The precision, the chain, LAS's offset and notes, the normals' matrix.
std::optional<Failed> planTransform(const TransformFileOptions& o, const io::PointLayout& inLayout,
                                    OutputPlan& plan) {
    // Double where the input or the output stores doubles, unless asked.
    if (o.precision == PrecisionMode::float64 ||
        (o.precision == PrecisionMode::automatic &&
         (inLayout.coordType == io::ScalarType::float64 ||
          plan.layout.coordType == io::ScalarType::float64)))
        plan.precision = Precision::float64;
    auto chain = resolveForApply(o.chain, plan.precision);
    if (!chain) return Failed{chain.error()};
    plan.chain = *chain;
    // LAS: an offset under which the transformed box fits int32, and the summary's notes.
    if (plan.layout.format == io::FileFormat::las) {
        auto las = io::fitLasOutput(plan.layout, *inLayout.las, plan.chain.transform);
        if (!las) return Failed{makeError(las.error().code, o.out + ": " + las.error().message)};
        plan.notes = std::move(*las);
    }
    if (inLayout.normals) {
        auto nm = vqm::normalMatrix(plan.chain.transform);
        if (!nm)
            return Failed{makeError(Errc::singular_matrix, o.in +
                                                               ": its normals cannot be "
                                                               "transformed: " +
                                                               nm.error().message)};
        plan.normalMatrix = *nm;
    }
    return std::nullopt;
}

// Everything from the writer's header to the renamed OUT: the elements before the points, the
// points through the pipeline, the elements after them, the writer's last buffer.
Status writeOutput(const TransformFileOptions& o, io::PointReader& reader, io::PointWriter& writer,
                   PointEngine& engine, const OutputPlan& plan, TempOutput& temp,
                   Progress& progress, RunResult& result) {
    const io::PointLayout& inLayout = reader.layout();
    auto t0 = Clock::now();
    if (auto s = writer.begin(); !s) return s;
    result.times.write += secondsSince(t0);
    // PLY's other elements and LAS's bytes after the points are copied around the points.
    const bool records = !inLayout.elements.empty();
    if (records)
        for (std::size_t e = 0; e < inLayout.vertexElement; ++e)
            if (auto s = copyElement(reader, plan.shard ? nullptr : &writer, e); !s) return s;
    if (plan.shard && *o.first != 0)
        if (auto s = reader.skip(*o.first); !s) return s;
    if (plan.toRead != 0)
        if (auto s = runPipeline(o, reader, writer, engine, plan.chain, plan.precision,
                                 plan.normalMatrix, plan.toRead, progress, result);
            !s)
            return s;
    if (!plan.shard) {
        if (records)
            for (std::size_t e = inLayout.vertexElement + 1; e < inLayout.elements.size(); ++e)
                if (auto s = copyElement(reader, &writer, e); !s) return s;
        t0 = Clock::now();
        if (auto s = reader.finish(); !s) return s;
        result.times.read += secondsSince(t0);
    }
    // The writer's last buffer is flushed here, and the header patched: write time too.
    t0 = Clock::now();
    if (auto s = writer.finish(result.points); !s) return s;
    result.times.write += secondsSince(t0);
    if (gSignal != 0) return interrupted();
    return temp.commit(o.out);
}

// The summary line (without "vqm: ").
std::string transformSummary(const TransformFileOptions& o, const OutputPlan& plan,
                             const RunResult& result, double seconds, std::string_view engine,
                             const std::string& why) {
    const Verification& v = result.verification;
    std::string line = "transform: " + std::to_string(result.points) + " points (" +
                       std::to_string(result.nan) + " NaN), " + figure("%.3g s", seconds) + ", " +
                       figure("%.4g", seconds > 0 ? double(result.points) / seconds / 1e6 : 0.0) +
                       " million points/s, " + std::string(engine) + ", " +
                       (plan.precision == Precision::float32 ? "float" : "double") +
                       " precision (read " + figure("%.3g s", result.times.read) + ", transform " +
                       figure("%.3g s", result.times.transform) + ", write " +
                       figure("%.3g s", result.times.write) + ")";
    if (o.verify) {
        line += ", verify: largest error " + figure("%.3g", v.maxAbs) + " (" +
                figure("%.3g", v.worstRatio) + " of the bound, " +
                (v.beyond == 0 ? "pass" : "FAIL") + ") over " +
                (result.stride == 1 ? "every point"
                                    : "a uniform sample of " + std::to_string(v.points) +
                                          " points (1 in " + std::to_string(result.stride) + ")");
    }
    if (o.device.by == DeviceChoice::By::automatic) line += "; " + why;
    for (const auto& n : plan.notes) line += "; " + n;
    return line;
}

std::string verifyFailure(const Verification& v) {
    return "--verify: " + std::to_string(v.beyond) +
           " coordinates beyond the bound (largest error " + figure("%.3g", v.maxAbs) + ", " +
           figure("%.3g", v.worstRatio) + " times the bound; first at point " +
           std::to_string(v.firstBeyond) + ")";
}

}  // namespace

ExitCode runTransformFile(const TransformFileOptions& o, const StreamFds& fds) {
    const auto start = Clock::now();
    const auto fail = [&](const Failed& f) {
        reportError(fds.err, f.error.message);
        return f.code;
    };
    Input in;
    OutputPlan plan;
    if (auto f = openInput(o, in)) return fail(*f);
    const io::PointLayout& inLayout = in.reader->layout();
    if (auto f = planRange(o, inLayout, in.outSpec, plan)) return fail(*f);
    if (auto f = planTransform(o, inLayout, plan)) return fail(*f);
    // The device, as vqm apply chooses it.
    ExitCode code = ExitCode::failure;
    auto opened = openCommandEngine(o.device, o.engine, fds.err, code);
    if (!opened) return code;
    OpenedEngine& device = *opened;

    SignalGuard signals;
    TempOutput temp;
    if (auto s = temp.create(o.out); !s) return fail({s.error()});
    auto writer = io::openPointWriter(temp.fd(), o.out, plan.layout, inLayout);
    if (!writer) return fail({writer.error()});
    // .f32 to .f32 in float: the coordinates stay floats from the read to the write.
    if (plan.precision == Precision::float32 && plan.layout.format == io::FileFormat::f32)
        (void)in.reader->readFloat();
    RunResult result;
    if (o.verify && inLayout.count && plan.toRead > o.verifyAllUpTo)
        result.stride = (plan.toRead + o.verifyAllUpTo - 1) / o.verifyAllUpTo;
    Progress progress(fds.err, !o.quiet,
                      inLayout.count ? std::optional<std::uint64_t>(plan.toRead) : std::nullopt);
    const Status status =
        writeOutput(o, *in.reader, **writer, *device.engine, plan, temp, progress, result);
    progress.clear();
    if (!status) return fail({status.error()});
    if (auto failure = device.validationFailure()) {
        reportError(fds.err, *failure);
        return ExitCode::failure;
    }
    if (!o.quiet) {
        const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
        reportError(fds.err, transformSummary(o, plan, result, seconds, device.engine->name(),
                                              device.plan.why));
    }
    if (result.verification.beyond != 0) {
        reportError(fds.err, verifyFailure(result.verification));
        return ExitCode::failure;
    }
    return ExitCode::success;
}

ExitCode transformCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    auto options = parseTransformFileOptions(args);
    if (!options) {
        reportError(fds.err, options.error().message);
        return ExitCode::usage;
    }
    if (options->help) return writeText(fds, transformHelp());
    return runTransformFile(*options, fds);
}

std::string_view transformHelp() {
    static const std::string text = std::string(kTransformIntro) +
                                    formatOptions(kTransformOptions, 14) +
                                    std::string(kTransformOutro);
    return text;
}

}  // namespace vqm::cli
