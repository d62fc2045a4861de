// GPU benchmarks: vqm::gpu::TransformPointsJob (and LocalToModelJob when it is built) beside
// the memcpy roofline of the host, in one binary so that every ratio is taken within one run.
//
//   Roofline   memcpy of the packed input's bytes on 1 and 2 threads (the host's copy rate;
//              on lavapipe the "device" is these same cores and this same memory).
//   Kernel     GPU time of the dispatches only, from timestamp queries
//              (RunStats::kernelSeconds), fed to UseManualTime: packed and vec4 layouts, the
//              quaternion and affine forms, 1M / 16M / 64M points, direct and forced staging,
//              and on the direct path every points-per-invocation variant of the shader.
//   End to end host memory to host memory (run() as a caller sees it: copies into the chunk
//              ring, dispatches, copies out), real time.
//   Hierarchy  10,000 instances of one 64-joint random tree, joints/s (kernel and end to end).
//
// Every row reports items/s (points or joints) and bytes/s counting bytes read plus bytes
// written by the kernel (kernel rows) or of the caller's arrays (end-to-end rows), so a row
// divided by the memcpy row of the same size is its fraction of the roofline
// (bench/gpu_report.py prints that table from --benchmark_out JSON). Each job runs once before
// its timed loop, so pipeline compilation and buffer allocation are excluded.
//
// Extra flags (taken out before Google Benchmark sees the rest):
//   --vqm_max_mpoints=N   leave out sizes above N million points (a short run: 1 keeps 1M)
//   --vqm_staging=0       leave out the forced-staging rows
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "bench_tree.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/transform_points.hpp"
#include "vqm/jobs.hpp"
#include "vqm/vqm.hpp"

#if VQM_BENCH_HAVE_GPU_HIERARCHY
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/hierarchy.hpp"
#endif

namespace {

using vqm::gpu::Context;
using vqm::gpu::TransformForm;

constexpr std::int64_t kM = 1 << 20;

// 64-byte aligned floats, written once (so every page is faulted in before any timing).
struct AlignedFloats {
    struct Free {
        void operator()(float* p) const { std::free(p); }
    };
    std::unique_ptr<float, Free> data;
    std::size_t size = 0;

    void ensure(std::size_t n, bool random) {
        if (n <= size) return;
        data.reset();
        const std::size_t bytes = (n * sizeof(float) + 63) / 64 * 64;
        data.reset(static_cast<float*>(std::aligned_alloc(64, bytes)));
        if (!data) throw std::bad_alloc();
        size = n;
        std::mt19937 gen(42);
        std::uniform_real_distribution<float> u(-100.0f, 100.0f);
        float* p = data.get();
        if (random) {
            for (std::size_t i = 0; i < n; ++i) p[i] = u(gen);
        } else {
            std::memset(p, 0, n * sizeof(float));
        }
    }
};

// One input and one output array, shared by every row (sized for the largest row run so far).
AlignedFloats& inputs() {
    static AlignedFloats a;
    return a;
}
AlignedFloats& outputs() {
    static AlignedFloats a;
    return a;
}

// One context per memory path, opened on first use: no validation, no pipeline cache on disk.
Context* context(bool staging) {
    static std::optional<Context> contexts[2];
    static std::string errors[2];
    auto& c = contexts[staging ? 1 : 0];
    if (!c && errors[staging ? 1 : 0].empty()) {
        vqm::gpu::ContextOptions o;
        o.forceStaging = staging;
        o.pipelineCache = false;
        auto r = Context::create(o);
        if (r)
            c.emplace(std::move(*r));
        else
            errors[staging ? 1 : 0] = r.error().message;
    }
    return c ? &*c : nullptr;
}

const vqm::VQM& benchTransform() {
    static const vqm::VQM t = [] {
        vqm::Mat3<float> M = vqm::diagonal(vqm::Vec3<float>(1.5f, 0.75f, 2.0f));
        M[1][0] = 0.25f;
        return vqm::VQM(vqm::Vec3<float>(1.0f, -2.0f, 3.0f), vqm::quatWXYZ(0.8f, 0.2f, -0.4f, 0.4f),
                        M);
    }();
    return t;
}

void setCounters(benchmark::State& state, std::int64_t items, std::int64_t bytesPerItem) {
    state.SetItemsProcessed(state.iterations() * items);
    state.SetBytesProcessed(state.iterations() * items * bytesPerItem);
}

// ---------------------------------------------------------------------------------------------
// Roofline: memcpy of n packed points (12 n bytes) on `threads` threads; bytes read + written.

void BM_Memcpy(benchmark::State& state, std::int64_t n, int threads) {
    const std::size_t floats = static_cast<std::size_t>(n) * 3;
    inputs().ensure(floats, true);
    outputs().ensure(floats, false);
    const float* in = inputs().data.get();
    float* out = outputs().data.get();
    const auto copy = [&](int t) {
        // 64-byte aligned slices, the last one takes the rest.
        const std::size_t per = (floats / threads + 15) / 16 * 16;
        const std::size_t b = std::min(floats, per * t);
        const std::size_t e = t + 1 == threads ? floats : std::min(floats, b + per);
        std::memcpy(out + b, in + b, (e - b) * sizeof(float));
    };
    for (auto _ : state) {
        if (threads == 1) {
            copy(0);
        } else {
            std::vector<std::thread> pool;
            for (int t = 1; t < threads; ++t) pool.emplace_back(copy, t);
            copy(0);
            for (auto& th : pool) th.join();
        }
        benchmark::DoNotOptimize(out);
        benchmark::ClobberMemory();
    }
    setCounters(state, n, 2 * 3 * sizeof(float));
}

// ---------------------------------------------------------------------------------------------
// The point transform.

struct TransformRow {
    std::int64_t n = 0;
    std::size_t stride = 3;
    TransformForm form = TransformForm::affine;
    bool staging = false;
    std::uint32_t ppi = 0;
    bool kernelOnly = true;
};

void BM_GpuTransform(benchmark::State& state, TransformRow row) {
    Context* ctx = context(row.staging);
    if (!ctx) {
        state.SkipWithError("no Vulkan context");
        return;
    }
    const std::size_t n = static_cast<std::size_t>(row.n);
    inputs().ensure(n * row.stride, true);
    outputs().ensure(n * row.stride, false);
    vqm::gpu::TransformPointsJob job;
    job.transform = benchTransform();
    job.input = {inputs().data.get(), n, row.stride};
    job.output = {outputs().data.get(), n, row.stride};
    job.form = row.form;
    job.pointsPerInvocation = row.ppi;
    // Warm-up: builds the pipeline, allocates the chunk ring, faults in its pages.
    if (auto s = job.run(*ctx); !s) {
        state.SkipWithError(s.error().message.c_str());
        return;
    }
    if (row.kernelOnly && !ctx->lastRunStats().timed) {
        state.SkipWithError("the queue has no timestamps");
        return;
    }
    for (auto _ : state) {
        if (auto s = job.run(*ctx); !s) {
            state.SkipWithError(s.error().message.c_str());
            break;
        }
        if (row.kernelOnly) state.SetIterationTime(ctx->lastRunStats().kernelSeconds);
    }
    const auto& stats = ctx->lastRunStats();
    state.counters["chunks"] = static_cast<double>(stats.chunks);
    state.counters["staged"] = stats.staged ? 1.0 : 0.0;
    // Kernel rows: the device buffers' bytes (the stride as it is); end to end: the caller's.
    setCounters(state, row.n, static_cast<std::int64_t>(2 * row.stride * sizeof(float)));
}

// ---------------------------------------------------------------------------------------------
// Hierarchy: 10,000 instances of one 64-joint random tree (the CPU benchmark's tree shape).

#if VQM_BENCH_HAVE_GPU_HIERARCHY
constexpr std::size_t kInstances = vqm::bench::kTreeInstances;
constexpr std::size_t kJoints = vqm::bench::kTreeJoints;

// The shared tree (bench_tree.hpp) and this file's outputs.
struct HierarchyData : vqm::bench::BenchTree {
    std::vector<vqm::VQM> models;

    HierarchyData() { models.resize(locals.size()); }
};

void BM_GpuHierarchy(benchmark::State& state, bool kernelOnly, bool staging) {
    Context* ctx = context(staging);
    if (!ctx) {
        state.SkipWithError("no Vulkan context");
        return;
    }
    static HierarchyData h;
    vqm::gpu::LocalToModelJob job;
    job.parents = h.parents;
    job.levels = &h.levels;
    job.instances = kInstances;
    job.locals = h.locals;
    job.models = h.models;
    if (auto s = job.run(*ctx); !s) {
        state.SkipWithError(s.error().message.c_str());
        return;
    }
    for (auto _ : state) {
        if (auto s = job.run(*ctx); !s) {
            state.SkipWithError(s.error().message.c_str());
            break;
        }
        if (kernelOnly) state.SetIterationTime(ctx->lastRunStats().kernelSeconds);
    }
    state.counters["dispatches"] = static_cast<double>(ctx->lastRunStats().dispatches);
    // A local read and a model written per joint (80 bytes each in std430).
    setCounters(state, static_cast<std::int64_t>(kInstances * kJoints), 2 * 80);
}
#endif

// Takes "--name=value" out of argv; returns the value or `fallback`.
std::string takeFlag(int& argc, char** argv, const std::string& name, const std::string& fallback) {
    const std::string prefix = "--" + name + "=";
    std::string value = fallback;
    int w = 1;
    for (int r = 1; r < argc; ++r) {
        const std::string a = argv[r];
        if (a.rfind(prefix, 0) == 0)
            value = a.substr(prefix.size());
        else
            argv[w++] = argv[r];
    }
    argc = w;
    return value;
}

}  // namespace

int main(int argc, char** argv) {
    const long maxM =
        std::strtol(takeFlag(argc, argv, "vqm_max_mpoints", "64").c_str(), nullptr, 10);
    const bool withStaging = takeFlag(argc, argv, "vqm_staging", "1") != "0";

    std::vector<std::int64_t> sizes;
    for (std::int64_t m : {1, 16, 64})
        if (m <= maxM) sizes.push_back(m);

    std::uint32_t defaultPpi = 1;
    std::string device = "none";
    if (Context* ctx = context(false)) {
        defaultPpi = vqm::gpu::defaultPointsPerInvocation(ctx->deviceInfo());
        device = ctx->deviceInfo().describe();
    }
    benchmark::AddCustomContext("vqm_gpu_device", device);
    benchmark::AddCustomContext("vqm_default_points_per_invocation", std::to_string(defaultPpi));

    const auto reg = [](const std::string& name, auto fn, auto... args) {
        return benchmark::RegisterBenchmark(name.c_str(), fn, args...)
            ->Unit(benchmark::kMillisecond);
    };

    for (std::int64_t m : sizes)
        for (int threads : {1, 2})
            reg("memcpy/" + std::to_string(threads) + "t/" + std::to_string(m) + "M", BM_Memcpy,
                m * kM, threads)
                ->UseRealTime();

    for (std::int64_t m : sizes) {
        for (bool kernelOnly : {true, false}) {
            for (bool staging : {false, true}) {
                if (staging && !withStaging) continue;
                for (std::size_t stride : {std::size_t(3), std::size_t(4)}) {
                    for (TransformForm form : {TransformForm::quaternion, TransformForm::affine}) {
                        // The default variant everywhere; the other variants of the shader
                        // beside it on the kernel rows of the direct path.
                        std::vector<std::uint32_t> ppis{defaultPpi};
                        if (kernelOnly && !staging)
                            for (std::uint32_t p : {1u, 4u, 8u, 16u})
                                if (p != defaultPpi) ppis.push_back(p);
                        for (std::uint32_t ppi : ppis) {
                            const TransformRow row{m * kM, stride, form, staging, ppi, kernelOnly};
                            const std::string name =
                                std::string("gpu_transform/") + (kernelOnly ? "kernel" : "e2e") +
                                (stride == 3 ? "/packed" : "/vec4") +
                                (form == TransformForm::affine ? "/affine" : "/quaternion") +
                                (staging ? "/staging" : "/direct") + "/ppi" + std::to_string(ppi) +
                                "/" + std::to_string(m) + "M";
                            auto* b = reg(name, BM_GpuTransform, row);
                            if (kernelOnly)
                                b->UseManualTime();
                            else
                                b->UseRealTime();
                        }
                    }
                }
            }
        }
    }

#if VQM_BENCH_HAVE_GPU_HIERARCHY
    for (bool kernelOnly : {true, false}) {
        auto* b = reg(
            std::string("gpu_hierarchy/") + (kernelOnly ? "kernel" : "e2e") + "/direct/10000x64",
            BM_GpuHierarchy, kernelOnly, false);
        if (kernelOnly)
            b->UseManualTime();
        else
            b->UseRealTime();
    }
#endif

    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
