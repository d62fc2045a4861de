// `vqm bench`: warm-up runs, then K timed repetitions of every job on every chosen device; the
// median and spread printed as a table and, with --json, written with the raw times.
#include "bench_command.hpp"

#include <fcntl.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "device_option.hpp"
#include "engines.hpp"
#include "option_table.hpp"
#include "vqm/hierarchy.hpp"
#include "vqm/jobs.hpp"
#include "vqm/native.hpp"
#include "vqm/skinning.hpp"
#include "vqm/vqm.hpp"

#if VQM_CLI_GPU
#include "device_copy.hpp"
#include "gpu_engine.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/gpu/skinning.hpp"
#include "vqm/gpu/transform_points.hpp"
#endif

namespace vqm::cli {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kWarmups = 2;
constexpr std::size_t kTreeJoints = 64;

double secondsSince(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// One measured row: a job on a device, its K times and what they mean.
struct Row {
    std::string device;
    std::string job;        // copy, memcpy, transform_points, local_to_model
    std::string layout;     // packed, vec4, tree64, chain, -
    std::string form;       // quaternion, affine, -
    std::string timing;     // kernel (GPU timestamps), e2e (host to host, wall), wall (CPU)
    std::size_t items = 0;  // points, joints or bytes copied
    std::string unit;       // points, joints, bytes
    double bytes = 0.0;     // bytes read + written per run
    std::vector<double> times;

    double median() const {
        std::vector<double> t = times;
        std::sort(t.begin(), t.end());
        const std::size_t n = t.size();
        return n == 0 ? 0.0 : n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
    }
    double minimum() const {
        return times.empty() ? 0.0 : *std::min_element(times.begin(), times.end());
    }
    double maximum() const {
        return times.empty() ? 0.0 : *std::max_element(times.begin(), times.end());
    }
};

struct DeviceReport {
    std::string name;     // "cpu" or the Vulkan device's name
    std::string kind;     // cpu, vulkan
    std::string details;  // driver, path
    std::string driver;
    double rooflineBytesPerSecond = 0.0;  // median of the copy row
    std::vector<Row> rows;
};

// The first line of /proc/<file> whose text starts with `key`, after the colon (trimmed).
std::string procField(const char* file, std::string_view key) {
    std::ifstream in(file);
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind(key, 0) == 0) {
            const auto colon = line.find(':');
            if (colon != std::string::npos) {
                std::string s = line.substr(colon + 1);
                s.erase(0, s.find_first_not_of(" \t"));
                return s;
            }
        }
    }
    return {};
}

// What the figures depend on beside the devices: the CPU, its cores, the memory, the kernel, the
// load from other work while the benchmark starts, and when.
struct Machine {
    std::string cpu = "unknown";
    unsigned cores = 0;
    double memoryGiB = 0.0;
    std::string kernel;
    std::string load;  // /proc/loadavg's 1, 5 and 15 minute averages
    std::string date;  // UTC, ISO 8601

    static Machine probe() {
        Machine m;
        if (auto c = procField("/proc/cpuinfo", "model name"); !c.empty()) m.cpu = c;
        m.cores = std::thread::hardware_concurrency();
        m.memoryGiB = std::strtod(procField("/proc/meminfo", "MemTotal").c_str(), nullptr) /
                      (1024.0 * 1024.0);  // kB
        utsname u{};
        if (::uname(&u) == 0) m.kernel = std::string(u.sysname) + " " + u.release;
        std::ifstream avg("/proc/loadavg");
        std::string a, b, c;
        if (avg >> a >> b >> c) m.load = a + " " + b + " " + c;
        const std::time_t now = std::time(nullptr);
        std::tm tm{};
        char buf[32];
        if (::gmtime_r(&now, &tm) && std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm))
            m.date = buf;
        return m;
    }
    std::string describe() const {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.1f GiB", memoryGiB);
        return cpu + ", " + std::to_string(cores) + " cores, " + buf + ", " + kernel;
    }
};

VQM benchTransform() {
    Mat3<float> M = diagonal(Vec3<float>(1.5f, 0.75f, 2.0f));
    M[1][0] = 0.25f;
    return VQM(Vec3<float>(1.0f, -2.0f, 3.0f), quatWXYZ(0.8f, 0.2f, -0.4f, 0.4f), M);
}

std::vector<float> randomFloats(std::size_t n, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> d(-100.0f, 100.0f);
    std::vector<float> v(n);
    for (float& x : v) x = d(rng);
    return v;
}

std::vector<std::int32_t> randomTree(std::size_t joints) {
    std::mt19937 rng(7);
    std::vector<std::int32_t> parents(joints, -1);
    for (std::size_t j = 1; j < joints; ++j)
        parents[j] =
            static_cast<std::int32_t>(std::uniform_int_distribution<std::size_t>(0, j - 1)(rng));
    return parents;
}

std::vector<std::int32_t> chain(std::size_t joints) {
    std::vector<std::int32_t> parents(joints);
    for (std::size_t j = 0; j < joints; ++j) parents[j] = static_cast<std::int32_t>(j) - 1;
    return parents;
}

std::vector<VQM> randomLocals(std::size_t n) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> d(-1.0f, 1.0f);
    std::vector<VQM> v;
    v.reserve(n);
    for (std::size_t i = 0; i < n; ++i)
        v.emplace_back(Vec3<float>(d(rng), d(rng), d(rng)),
                       quatWXYZ(1.0f, 0.1f * d(rng), 0.1f * d(rng), 0.1f * d(rng)),
                       diagonal(Vec3<float>(1.0f + 0.01f * d(rng), 1.0f, 1.0f)));
    return v;
}

// A hierarchy case: the parents, the instances and the inputs, shared by every device.
struct HierarchyCase {
    std::string layout;
    std::vector<std::int32_t> parents;
    HierarchyLevels levels;
    std::size_t instances = 1;
    std::vector<VQM> locals;
    std::vector<VQM> models;
};

std::vector<HierarchyCase> hierarchyCases(std::size_t size) {
    std::vector<HierarchyCase> cases(2);
    cases[0].layout = "tree64";
    cases[0].parents = randomTree(kTreeJoints);
    cases[0].instances = std::max<std::size_t>(1, size / kTreeJoints);
    cases[1].layout = "chain";
    cases[1].parents = chain(std::min<std::size_t>(size, std::size_t(1) << 20));
    cases[1].instances = 1;
    for (auto& c : cases) {
        c.levels = analyzeHierarchy(c.parents).value();
        c.locals = randomLocals(c.parents.size() * c.instances);
        c.models.resize(c.locals.size());
    }
    return cases;
}

// Runs `once` kWarmups times, then `repetitions` times; `once` appends its samples itself.
Status repeat(std::size_t repetitions, const std::function<Status(bool record)>& once) {
    for (std::size_t i = 0; i < kWarmups; ++i)
        if (auto s = once(false); !s) return s;
    for (std::size_t i = 0; i < repetitions; ++i)
        if (auto s = once(true); !s) return s;
    return {};
}

Row makeRow(const std::string& device, std::string job, std::string layout, std::string form,
            std::string timing, std::size_t items, std::string unit, double bytes) {
    Row r;
    r.device = device;
    r.job = std::move(job);
    r.layout = std::move(layout);
    r.form = std::move(form);
    r.timing = std::move(timing);
    r.items = items;
    r.unit = std::move(unit);
    r.bytes = bytes;
    return r;
}

// The host's memcpy rate: packed points' bytes copied, read + written, split over every thread
// of the native path's pool (as the native jobs are), in one contiguous piece per thread.
Result<Row> memcpyRow(const std::string& device, std::size_t size, std::size_t repetitions) {
    const std::size_t bytes = size * 3 * sizeof(float);
    std::vector<std::byte> src(bytes, std::byte{1}), dst(bytes, std::byte{0});
    Row row = makeRow(device, "memcpy", "-", "-", "wall", bytes, "bytes", 2.0 * double(bytes));
    native::ThreadPool& pool = native::defaultPool();
    const unsigned threads = pool.threadCount();
    const std::size_t grain = ((bytes + threads - 1) / threads + 63) / 64 * 64;
    struct Copy {
        const std::byte* src;
        std::byte* dst;
        static void piece(void* c, std::size_t b, std::size_t e) noexcept {
            const auto* x = static_cast<const Copy*>(c);
            std::memcpy(x->dst + b, x->src + b, e - b);
        }
    } copy{src.data(), dst.data()};
    auto s = repeat(repetitions, [&](bool record) -> Status {
        const auto t0 = Clock::now();
        pool.parallelFor(bytes, std::max<std::size_t>(grain, 64), threads, &Copy::piece, &copy);
        const double t = secondsSince(t0);
        if (record) row.times.push_back(t);
        return {};
    });
    if (!s) return s.error();
    return row;
}

// Linear blend skinning input: `vertices` vertices with positions and normals, 4 influences
// each over a 64-joint skin, one instance; the palette made once (outside the timing).
struct SkinningCase {
    static constexpr std::uint32_t kInfluences = 4;
    std::vector<glm::vec3> positions, normals, outPositions, outNormals;
    std::vector<std::uint32_t> joints;
    std::vector<float> weights;
    std::vector<SkinPaletteStd430> palette;

    static Result<SkinningCase> make(std::size_t vertices) {
        SkinningCase c;
        std::mt19937 rng(13);
        std::uniform_real_distribution<float> d(-1.0f, 1.0f), w(0.05f, 1.0f);
        std::uniform_int_distribution<std::uint32_t> j(0, kTreeJoints - 1);
        c.positions.resize(vertices);
        c.normals.resize(vertices);
        for (std::size_t v = 0; v < vertices; ++v) {
            c.positions[v] = glm::vec3(d(rng), d(rng), d(rng)) * 50.0f;
            c.normals[v] = glm::normalize(glm::vec3(d(rng), d(rng), 1.5f));
        }
        c.joints.resize(vertices * kInfluences);
        c.weights.resize(vertices * kInfluences);
        for (auto& x : c.joints) x = j(rng);
        for (auto& x : c.weights) x = w(rng);
        const std::vector<VQM> globals = randomLocals(kTreeJoints);
        const std::vector<glm::mat4> inverseBind(kTreeJoints, glm::mat4(1.0f));
        c.palette.resize(kTreeJoints);
        if (auto s = makeSkinPalette<float>(globals, inverseBind, 1, c.palette); !s)
            return s.error();
        c.outPositions.resize(vertices);
        c.outNormals.resize(vertices);
        return c;
    }
    SkinnedMeshView mesh() const {
        return {positions.size(), positions, normals, {}, kInfluences, joints, weights};
    }
    // Bytes read + written per vertex: position and normal in and out, joints and weights.
    static constexpr double bytesPerVertex() {
        return 4.0 * sizeof(glm::vec3) + kInfluences * (sizeof(std::uint32_t) + sizeof(float));
    }
};

// Runs a CPU job `repetitions` times (after the warm-ups), wall time, into `row`.
template <typename Run>
Status timeCpuJob(DeviceReport& report, const Run& run, std::size_t repetitions, Row row) {
    auto s = repeat(repetitions, [&](bool record) -> Status {
        const auto t0 = Clock::now();
        auto r = run();
        const double t = secondsSince(t0);
        if (!r) return r;
        if (record) row.times.push_back(t);
        return {};
    });
    if (!s) return s;
    report.rows.push_back(std::move(row));
    return {};
}

Status benchCpu(DeviceReport& report, std::size_t size, std::size_t repetitions,
                std::vector<HierarchyCase>& hierarchies, SkinningCase* skinning) {
    report.name = "cpu";
    report.kind = "cpu";
    report.driver = "vqm native";
    report.details = std::string("native path ") + native::pathName(native::bestPath()) + ", " +
                     std::to_string(native::defaultPool().threadCount()) + " threads";
    auto copy = memcpyRow("cpu", size, repetitions);
    if (!copy) return copy.error();
    copy->job = "copy";
    report.rooflineBytesPerSecond = copy->bytes / copy->median();
    report.rows.push_back(*copy);

    const VQM transform = benchTransform();
    for (std::size_t stride : {std::size_t(3), std::size_t(4)}) {
        const std::vector<float> in = randomFloats(size * stride, 3);
        std::vector<float> out(size * stride, 0.0f);
        Row row = makeRow("cpu", "transform_points", stride == 3 ? "packed" : "vec4", "-", "wall",
                          size, "points", 2.0 * double(size * stride * sizeof(float)));
        TransformPointsJob<float> job;
        job.transform = transform;
        job.input = {in.data(), size, stride};
        job.output = {out.data(), size, stride};
        const auto run = [&] { return native::run(job); };
        if (auto s = timeCpuJob(report, run, repetitions, std::move(row)); !s) return s;
    }
    for (auto& c : hierarchies) {
        Row row = makeRow("cpu", "local_to_model", c.layout, "-", "wall", c.locals.size(), "joints",
                          2.0 * double(c.locals.size() * sizeof(VQM)));
        LocalToModelJob<float> job;
        job.parents = c.parents;
        job.levels = &c.levels;
        job.instances = c.instances;
        job.locals = c.locals;
        job.models = c.models;
        const auto run = [&] { return native::run(job); };
        if (auto s = timeCpuJob(report, run, repetitions, std::move(row)); !s) return s;
    }
    // Skinning: the CPU reference (one thread; there is no native skinning path yet).
    if (skinning) {
        Row row = makeRow("cpu", "skinning", "lbs4", "reference", "wall", size, "vertices",
                          double(size) * SkinningCase::bytesPerVertex());
        SkinningJob<float> job;
        job.mesh = skinning->mesh();
        job.jointCount = kTreeJoints;
        job.palette = skinning->palette;
        job.positions = skinning->outPositions;
        job.normals = skinning->outNormals;
        const auto run = [&] { return job.run(); };
        if (auto s = timeCpuJob(report, run, repetitions, std::move(row)); !s) return s;
    }
    return {};
}

#if VQM_CLI_GPU
// The device's own copy bandwidth: vkCmdCopyBuffer between two device-local buffers, timed by
// timestamps (wall time of the submission where the queue has none).
Result<Row> deviceCopyRow(gpu::Context& ctx, const std::string& device, std::size_t size,
                          std::size_t repetitions) {
    const std::uint64_t bytes = std::max<std::uint64_t>(size * 4 * sizeof(float), 1 << 16);
    auto times = bench::timeDeviceCopy(ctx, bytes, kWarmups, repetitions);
    if (!times) return times.error();
    Row row = makeRow(device, "copy", "-", "-", times->kernel ? "kernel" : "e2e",
                      std::size_t(bytes), "bytes", 2.0 * double(bytes));
    row.times = std::move(times->seconds);
    return row;
}

// Runs a GPU job `repetitions` times (after the warm-ups): wall time into an end-to-end copy of
// `row`, GPU timestamps into a kernel copy; the kernel row is kept only when the queue has
// timestamps.
template <typename Run>
Status timeGpuJob(DeviceReport& report, gpu::Context& ctx, const Run& run, std::size_t repetitions,
                  const Row& row) {
    Row kernel = row, e2e = row;
    kernel.timing = "kernel";
    e2e.timing = "e2e";
    auto s = repeat(repetitions, [&](bool record) -> Status {
        const auto t0 = Clock::now();
        auto r = run();
        const double t = secondsSince(t0);
        if (!r) return r;
        if (record) {
            e2e.times.push_back(t);
            if (ctx.lastRunStats().timed) kernel.times.push_back(ctx.lastRunStats().kernelSeconds);
        }
        return {};
    });
    if (!s) return s;
    if (!kernel.times.empty()) report.rows.push_back(std::move(kernel));
    report.rows.push_back(std::move(e2e));
    return {};
}

Status benchVulkan(DeviceReport& report, gpu::Context& ctx, std::size_t size,
                   std::size_t repetitions, std::vector<HierarchyCase>& hierarchies,
                   SkinningCase& skinning) {
    const gpu::DeviceInfo& info = ctx.deviceInfo();
    report.name = info.name;
    report.kind = "vulkan";
    report.driver = info.driverName + (info.driverInfo.empty() ? "" : " " + info.driverInfo);
    report.details = info.describe();
    const std::string dev = info.name;
    auto copy = deviceCopyRow(ctx, dev, size, repetitions);
    if (!copy) return copy.error();
    report.rooflineBytesPerSecond = copy->bytes / copy->median();
    report.rows.push_back(*copy);

    const VQM transform = benchTransform();
    for (std::size_t stride : {std::size_t(3), std::size_t(4)}) {
        const std::vector<float> in = randomFloats(size * stride, 3);
        std::vector<float> out(size * stride, 0.0f);
        for (auto form : {gpu::TransformForm::quaternion, gpu::TransformForm::affine}) {
            const std::string layout = stride == 3 ? "packed" : "vec4";
            const std::string formName =
                form == gpu::TransformForm::quaternion ? "quaternion" : "affine";
            const double bytes = 2.0 * double(size * stride * sizeof(float));
            const Row row =
                makeRow(dev, "transform_points", layout, formName, "", size, "points", bytes);
            TransformPointsJob<float> job;
            job.transform = transform;
            job.input = {in.data(), size, stride};
            job.output = {out.data(), size, stride};
            const auto run = [&] { return gpu::run(ctx, job, {form}); };
            if (auto s = timeGpuJob(report, ctx, run, repetitions, row); !s) return s;
        }
    }
    for (auto& c : hierarchies) {
        const double bytes = 2.0 * double(c.locals.size() * sizeof(VQM));
        const Row row =
            makeRow(dev, "local_to_model", c.layout, "-", "", c.locals.size(), "joints", bytes);
        LocalToModelJob<float> job;
        job.parents = c.parents;
        job.levels = &c.levels;
        job.instances = c.instances;
        job.locals = c.locals;
        job.models = c.models;
        const auto run = [&] { return gpu::run(ctx, job); };
        if (auto s = timeGpuJob(report, ctx, run, repetitions, row); !s) return s;
    }
    {
        // Skinning with the host's palette: the kernel, and end to end (the mesh uploaded, the
        // vertices skinned and read back) as a caller of gpu::run(ctx, SkinningJob) sees it.
        const double bytes = double(size) * SkinningCase::bytesPerVertex();
        const Row row = makeRow(dev, "skinning", "lbs4", "-", "", size, "vertices", bytes);
        SkinningJob<float> job;
        job.mesh = skinning.mesh();
        job.jointCount = kTreeJoints;
        job.palette = skinning.palette;
        job.positions = skinning.outPositions;
        job.normals = skinning.outNormals;
        const auto run = [&] { return gpu::run(ctx, job); };
        if (auto s = timeGpuJob(report, ctx, run, repetitions, row); !s) return s;
    }
    return {};
}
#endif

std::string formatTable(const std::vector<DeviceReport>& reports, const Row& hostMemcpy,
                        const Machine& machine, std::size_t repetitions) {
    const double memcpyRate = hostMemcpy.bytes / hostMemcpy.median();
    std::string out = "machine: " + machine.describe() + "\n";
    out += "date: " + machine.date + ", load average " + machine.load + "\n";
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "runs: %zu warm-up, then %zu timed; median, min and max of the timed runs\n",
                  kWarmups, repetitions);
    out += buf;
    std::snprintf(buf, sizeof buf,
                  "host memcpy: %.2f GB/s (%zu bytes, %u threads, median, read + written)\n",
                  memcpyRate / 1e9, hostMemcpy.items, native::defaultPool().threadCount());
    out += buf;
    for (const auto& d : reports) {
        out += "\ndevice: " + d.name + " (" + d.kind + "), driver: " + d.driver + "\n";
        out += "  " + d.details + "\n";
        std::snprintf(buf, sizeof buf, "  roofline (device copy, read + written): %.2f GB/s\n",
                      d.rooflineBytesPerSecond / 1e9);
        out += buf;
        std::snprintf(buf, sizeof buf,
                      "  %-17s %-7s %-10s %-6s %10s %11s %11s %11s %12s %8s %6s %6s\n", "job",
                      "layout", "form", "timing", "size", "median ms", "min ms", "max ms",
                      "items/s", "GB/s", "roof", "memcpy");
        out += buf;
        for (const auto& r : d.rows) {
            const double m = r.median();
            const double rate = r.bytes / m;
            std::snprintf(
                buf, sizeof buf,
                "  %-17s %-7s %-10s %-6s %10zu %11.4f %11.4f %11.4f %12.4g %8.2f %6.3f %6.3f\n",
                r.job.c_str(), r.layout.c_str(), r.form.c_str(), r.timing.c_str(), r.items, m * 1e3,
                r.minimum() * 1e3, r.maximum() * 1e3, double(r.items) / m, rate / 1e9,
                d.rooflineBytesPerSecond > 0 ? rate / d.rooflineBytesPerSecond : 0.0,
                rate / memcpyRate);
            out += buf;
        }
    }
    return out;
}

nlohmann::json rowJson(const Row& r, double roofline, double memcpyRate) {
    const double m = r.median();
    return {{"device", r.device},
            {"job", r.job},
            {"layout", r.layout},
            {"form", r.form},
            {"timing", r.timing},
            {"size", r.items},
            {"unit", r.unit},
            {"bytes", r.bytes},
            {"median_s", m},
            {"min_s", r.minimum()},
            {"max_s", r.maximum()},
            {"items_per_s", double(r.items) / m},
            {"gb_per_s", r.bytes / m / 1e9},
            {"roofline_fraction", roofline > 0 ? r.bytes / m / roofline : 0.0},
            {"memcpy_fraction", memcpyRate > 0 ? r.bytes / m / memcpyRate : 0.0},
            {"times_s", r.times}};
}

Result<std::size_t> parseCount(std::string_view name, std::string_view value, std::size_t max) {
    std::size_t n = 0;
    const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
    if (ec != std::errc() || p != value.data() + value.size() || n == 0 || n > max)
        return makeError(Errc::invalid_argument,
                         "bench: " + std::string(name) + " wants a whole number from 1 to " +
                             std::to_string(max) + ", not '" + printable(value) + "'");
    return n;
}

constexpr std::string_view kBenchIntro =
    R"(Usage: vqm bench [--device all|cpu|gpu|INDEX|NAME] [--size N] [--json FILE] [--repetitions K]

Measures VQM throughput on the chosen devices: the native CPU path ("cpu") and, with --device
all (the default), every usable Vulkan device too. For each device: its own copy bandwidth
(the CPU: memcpy; Vulkan: vkCmdCopyBuffer between device buffers, GPU timestamps; bytes read
plus written) as the roofline, and the host's memcpy rate; the point transform (packed and vec4
layouts; on Vulkan both shader forms, quaternion and affine, kernel-only by GPU timestamps and
end to end, host memory to host memory, wall time); hierarchy concatenation, joints a second
(instances of a 64-joint tree, and one deep chain); linear blend skinning, vertices a second
(4 influences, positions and normals; the CPU reference, and on Vulkan the skinning job
kernel-only and end to end). The machine (CPU, cores, memory,
kernel, load average, date) and each device's driver come first. Two warm-up runs first
(pipeline compilation stays out of the figures), then K repetitions: the table gives the
median and the spread (min, max), items a second, GB/s, and the fraction of the device's
roofline and of the host's memcpy (on all threads).

)";

constexpr OptionSpec benchRow(std::string_view name, std::string_view value,
                              std::string_view defaultValue, std::string_view help) {
    return option(name, value, defaultValue, help).withRepeat(Repeat::refusedBeforeValue);
}

// vqm bench's options; --help lists them at column 21.
constexpr OptionRow<BenchOptions> kBenchOptions[] = {
    {benchRow("--device", "D", "all",
              "all (default), cpu, gpu, a Vulkan device's INDEX or NAME (vqm devices)"),
     [](BenchOptions& o, std::string_view v) -> Status {
         if (v != "all") {
             auto c = parseDeviceChoice(v);
             if (!c) return makeError(Errc::invalid_argument, "bench: " + c.error().message);
         }
         o.device = std::string(v);
         return {};
     }},
    {benchRow("--size", "N", "1048576",
              "points per transform run, joints per hierarchy run, vertices per\n"
              "skinning run (default 1048576)"),
     [](BenchOptions& o, std::string_view v) -> Status {
         auto n = parseCount("--size", v, std::size_t(1) << 30);
         if (!n) return n.error();
         o.size = *n;
         return {};
     }},
    {benchRow("--repetitions", "K", "5", "timed repetitions after the warm-up (default 5)"),
     [](BenchOptions& o, std::string_view v) -> Status {
         auto n = parseCount("--repetitions", v, 100000);
         if (!n) return n.error();
         o.repetitions = *n;
         return {};
     }},
    {benchRow("--json", "FILE", "",
              "also write everything (machine, devices, rows, raw times) as JSON"),
     [](BenchOptions& o, std::string_view v) -> Status {
         if (v.empty()) return makeError(Errc::invalid_argument, "bench: --json needs a file name");
         o.json = std::string(v);
         return {};
     }},
    {helpOptionSpec()},
};

}  // namespace

std::string_view benchHelp() {
    static const std::string text = std::string(kBenchIntro) + formatOptions(kBenchOptions, 21);
    return text;
}

// -h/--help anywhere is noted and the parse goes on: a bad option after it is still an error.
Result<BenchOptions> parseBenchOptions(std::span<const std::string_view> args) {
    BenchOptions o;
    CommandSyntax syntax;
    syntax.command = "bench";
    syntax.unknownOption = syntax.refusePositional =
        "bench: unexpected argument '%s' (see vqm bench --help)";
    syntax.helpStops = false;
    syntax.errorPrefix = "bench: ";
    syntax.splitDashDashOnly = true;
    auto parsed = parseOptions(syntax, kBenchOptions, args, o);
    if (!parsed) return parsed.error();
    o.help = parsed->help;
    return o;
}

namespace {

// The devices --device names: "cpu" is the native path; Vulkan devices by index.
struct BenchTargets {
    bool cpu = false;
    std::vector<std::uint32_t> vulkan;
};

std::variant<BenchTargets, OpenFailure> benchTargets(const std::string& device) {
    BenchTargets t;
    const DeviceInventory inv = probeDevices();
    if (device == "all") {
        t.cpu = true;
        for (const auto& d : inv.devices)
            if (d.refusal.empty()) t.vulkan.push_back(d.index);
        return t;
    }
    auto plan = chooseDevice(parseDeviceChoice(device).value(), inv);
    if (!plan)
        return OpenFailure{
            "bench: " + plan.error().message,
            plan.error().code == Errc::invalid_argument ? ExitCode::usage : ExitCode::failure};
    if (plan->target == DevicePlan::Target::cpu)
        t.cpu = true;
    else
        t.vulkan.push_back(plan->index);
    return t;
}

// Every Vulkan device of `targets` in turn, each on its own context (validated when asked);
// the validation messages they drew are added to `validationMessages`.
Status benchVulkanDevices(const BenchTargets& targets, const BenchOptions& options,
                          std::vector<HierarchyCase>& hierarchies, SkinningCase& skinning,
                          int errFd, std::vector<DeviceReport>& reports,
                          unsigned& validationMessages) {
#if VQM_CLI_GPU
    for (std::uint32_t index : targets.vulkan) {
        std::shared_ptr<ValidationSink> sink;
        if (validationRequested()) {
            sink = std::make_shared<ValidationSink>();
            sink->errFd = errFd;
        }
        {
            gpu::ContextOptions o;
            o.pipelineCache = false;
            auto ctx = openVulkanContext(index, sink, o);
            if (!ctx) return makeError(ctx.error().code, "bench: " + ctx.error().message);
            DeviceReport r;
            if (auto s =
                    benchVulkan(r, *ctx, options.size, options.repetitions, hierarchies, skinning);
                !s)
                return makeError(s.error().code,
                                 "bench: " + ctx->deviceInfo().name + ": " + s.error().message);
            reports.push_back(std::move(r));
        }
        if (sink) validationMessages += sink->count.load();
    }
    return {};
#else
    (void)options, (void)hierarchies, (void)skinning, (void)errFd, (void)reports,
        (void)validationMessages;
    if (targets.vulkan.empty()) return {};
    return makeError(Errc::unsupported,
                     "bench: this vqm was built without Vulkan (VQM_BUILD_GPU=OFF)");
#endif
}

// Everything of the run as --json writes it.
nlohmann::json benchJson(const BenchOptions& options, const Machine& machine, const Row& hostMemcpy,
                         const std::vector<DeviceReport>& reports) {
    nlohmann::json j;
    const double memcpyRate = hostMemcpy.bytes / hostMemcpy.median();
    j["machine"] = {{"cpu", machine.cpu},
                    {"cores", machine.cores},
                    {"memory_gib", machine.memoryGiB},
                    {"kernel", machine.kernel},
                    {"load_average", machine.load},
                    {"date", machine.date},
                    {"description", machine.describe()}};
    j["options"] = {{"device", options.device},
                    {"size", options.size},
                    {"repetitions", options.repetitions},
                    {"warmups", kWarmups}};
    j["host_memcpy"] = rowJson(hostMemcpy, 0.0, memcpyRate);
    j["host_memcpy"]["threads"] = native::defaultPool().threadCount();
    j["devices"] = nlohmann::json::array();
    j["rows"] = nlohmann::json::array();
    for (const auto& d : reports) {
        j["devices"].push_back({{"name", d.name},
                                {"kind", d.kind},
                                {"driver", d.driver},
                                {"details", d.details},
                                {"roofline_bytes_per_s", d.rooflineBytesPerSecond}});
        for (const auto& r : d.rows)
            j["rows"].push_back(rowJson(r, d.rooflineBytesPerSecond, memcpyRate));
    }
    return j;
}

// The measurements of every target, the CPU first. Errors carry their "bench: ..." message.
Status runBench(const BenchOptions& options, const BenchTargets& targets, int errFd,
                Row& hostMemcpy, std::vector<DeviceReport>& reports, unsigned& validationMessages) {
    std::vector<HierarchyCase> hierarchies = hierarchyCases(options.size);
    auto skinning = SkinningCase::make(options.size);
    if (!skinning)
        return makeError(skinning.error().code,
                         "bench: skinning input: " + skinning.error().message);
    auto memcpy = memcpyRow("host", options.size, options.repetitions);
    if (!memcpy) return makeError(memcpy.error().code, "bench: memcpy: " + memcpy.error().message);
    hostMemcpy = std::move(*memcpy);
    if (targets.cpu) {
        DeviceReport r;
        if (auto s = benchCpu(r, options.size, options.repetitions, hierarchies, &*skinning); !s)
            return makeError(s.error().code, "bench: cpu: " + s.error().message);
        reports.push_back(std::move(r));
    }
    return benchVulkanDevices(targets, options, hierarchies, *skinning, errFd, reports,
                              validationMessages);
}

}  // namespace

ExitCode benchCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    auto options = parseBenchOptions(args);
    if (!options) {
        reportError(fds.err, options.error().message);
        return ExitCode::usage;
    }
    if (options->help)
        return writeAll(fds.out, benchHelp()) ? ExitCode::success : ExitCode::failure;
    auto targets = benchTargets(options->device);
    if (auto* failed = std::get_if<OpenFailure>(&targets)) {
        reportError(fds.err, failed->message);
        return failed->code;
    }
    const Machine machine = Machine::probe();
    Row hostMemcpy;
    std::vector<DeviceReport> reports;
    unsigned validationMessages = 0;
    if (auto s = runBench(*options, std::get<BenchTargets>(targets), fds.err, hostMemcpy, reports,
                          validationMessages);
        !s) {
        reportError(fds.err, s.error().message);
        return ExitCode::failure;
    }
    if (!writeAll(fds.out, formatTable(reports, hostMemcpy, machine, options->repetitions))) {
        reportError(fds.err, std::string("standard output: write failed: ") + std::strerror(errno));
        return ExitCode::failure;
    }
    if (!options->json.empty()) {
        std::ofstream f(options->json);
        f << benchJson(*options, machine, hostMemcpy, reports).dump(2) << "\n";
        f.close();
        if (!f) {
            reportError(fds.err, "bench: cannot write " + printable(options->json, 200));
            return ExitCode::failure;
        }
    }
    if (validationMessages != 0) {
        reportError(fds.err, "the Vulkan validation layer reported " +
                                 std::to_string(validationMessages) + " message(s)");
        return ExitCode::failure;
    }
    return ExitCode::success;
}

}  // namespace vqm::cli
