// GPU benchmarks: vqm::gpu::run of a TransformPointsJob (and a LocalToModelJob when built) beside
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
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "bench_tree.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/transform_points.hpp"
#include "vqm/jobs.hpp"
#include "vqm/vqm.hpp"

#if VQM_BENCH_UNIFORM_EXPERIMENT
#include <cstdint>  // before the generated headers, which lack it
#include "transform_texel_s0_p16_g1.h"
#include "transform_texel_s0_p4_g1.h"
#include "transform_texel_s0_p8_g0.h"
#include "transform_texel_s0_p8_g1.h"
#include "transform_texel_s1_p8_g1.h"
#include "transform_uniform_q16.h"
#include "transform_uniform_q8.h"
#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#endif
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
    vqm::TransformPointsJob<float> job;
    job.transform = benchTransform();
    job.input = {inputs().data.get(), n, row.stride};
    job.output = {outputs().data.get(), n, row.stride};
    const vqm::gpu::TransformPointsOptions options{row.form, row.ppi};
    // Warm-up: builds the pipeline, allocates the chunk ring, faults in its pages.
    if (auto s = vqm::gpu::run(*ctx, job, options); !s) {
        state.SkipWithError(s.error().message.c_str());
        return;
    }
    if (row.kernelOnly && !ctx->lastRunStats().timed) {
        state.SkipWithError("the queue has no timestamps");
        return;
    }
    for (auto _ : state) {
        if (auto s = vqm::gpu::run(*ctx, job, options); !s) {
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
// The lavapipe experiment (bench/shaders/transform_uniform.comp, bench/NOTES.md): one
// invocation per workgroup, so that every SSBO address is uniform; 4 q points per workgroup,
// in place in one shared (direct) buffer; kernel time by timestamps over all the dispatches.

#if VQM_BENCH_UNIFORM_EXPERIMENT
using vqm::gpu::Buffer;
using vqm::gpu::ComputeLayout;
using vqm::gpu::ComputePipeline;
using vqm::gpu::DescriptorSets;
using vqm::gpu::MemoryUse;
using vqm::gpu::SpecConstant;

// The affine rows [R M | v] of the benchmarks' transform, in a uniform buffer.
Buffer* affineParams(Context& ctx) {
    static std::optional<Buffer> b;
    if (!b) {
        auto r = Buffer::create(ctx, 48, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, MemoryUse::shared);
        if (!r) return nullptr;
        const vqm::Mat4<float> m = vqm::toMatrix(benchTransform());
        float rows[12];
        for (int row = 0; row < 3; ++row)
            for (int c = 0; c < 4; ++c) rows[row * 4 + c] = m[c][row];
        std::memcpy(r->mapped(), rows, sizeof rows);
        b.emplace(std::move(*r));
    }
    return &*b;
}

// A shared (direct) buffer of `points` packed points for `usage`, holding the benchmark input.
Buffer* pointBuffer(Context& ctx, int slot, std::uint64_t points, VkBufferUsageFlags usage) {
    static std::optional<Buffer> b[2];
    static std::uint64_t sized[2] = {0, 0};
    static VkBufferUsageFlags usages[2] = {0, 0};
    if (!b[slot] || sized[slot] != points || usages[slot] != usage) {
        b[slot].reset();
        auto r = Buffer::create(ctx, points * 12, usage, MemoryUse::shared);
        if (!r) return nullptr;
        inputs().ensure(points * 3, true);
        std::memcpy(r->mapped(), inputs().data.get(), points * 12);
        b[slot].emplace(std::move(*r));
        sized[slot] = points;
        usages[slot] = usage;
    }
    return &*b[slot];
}

// Times what `record` records (after one warm-up run) by timestamps around it; n points.
void timeExperiment(benchmark::State& state, Context& ctx, std::int64_t n,
                    const std::function<void(VkCommandBuffer)>& record) {
    auto sub = vqm::gpu::Submission::create(ctx);
    auto queries = vqm::gpu::TimestampQueries::create(ctx, 2);
    if (!sub || !queries || !queries->supported()) {
        state.SkipWithError("no submission or no timestamps");
        return;
    }
    const auto once = [&]() -> std::optional<double> {
        auto cb = sub->begin();
        if (!cb) return std::nullopt;
        queries->reset(*cb, 0, 2);
        queries->write(*cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0);
        record(*cb);
        queries->write(*cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
        if (!sub->submit() || !sub->wait()) return std::nullopt;
        auto e = queries->elapsedSeconds(0, 1);
        return e ? std::optional<double>(*e) : std::nullopt;
    };
    if (!once()) {
        state.SkipWithError("the experiment's dispatch failed");
        return;
    }
    for (auto _ : state) {
        const auto t = once();
        if (!t) {
            state.SkipWithError("the experiment's dispatch failed");
            break;
        }
        state.SetIterationTime(*t);
    }
    setCounters(state, n, 2 * 3 * sizeof(float));
}

// transform_uniform.comp: one invocation per workgroup, 4 quads points each, in place.
void BM_UniformExperiment(benchmark::State& state, std::int64_t n, std::uint32_t quads) {
    Context* ctx = context(false);
    if (!ctx) {
        state.SkipWithError("no Vulkan context");
        return;
    }
    const std::uint64_t perGroup = 4ull * quads;
    const std::uint64_t groups = (static_cast<std::uint64_t>(n) + perGroup - 1) / perGroup;
    Buffer* params = affineParams(*ctx);
    Buffer* points = pointBuffer(*ctx, 0, groups * perGroup, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    auto layout = ComputeLayout::create(
        *ctx, {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
        sizeof(std::uint32_t));
    if (!params || !points || !layout) {
        state.SkipWithError("cannot create the experiment's buffers or layout");
        return;
    }
    const std::span<const std::uint32_t> spirv =
        quads == 8 ? std::span<const std::uint32_t>(k_transform_uniform_q8)
                   : std::span<const std::uint32_t>(k_transform_uniform_q16);
    const SpecConstant one[] = {{0, 1}};
    auto pipe = ComputePipeline::create(*ctx, *layout, spirv, one);
    auto sets = DescriptorSets::create(*ctx, *layout, 1);
    if (!pipe || !sets) {
        state.SkipWithError("cannot create the experiment's pipeline");
        return;
    }
    sets->write(0, {{params->handle()}, {points->handle()}});
    const std::uint64_t maxGroups = ctx->maxGroupsPerDispatch();
    timeExperiment(state, *ctx, n, [&](VkCommandBuffer cb) {
        pipe->bind(cb, *layout, (*sets)[0]);
        for (std::uint64_t g = 0; g < groups; g += maxGroups) {
            layout->push(cb, static_cast<std::uint32_t>(g));
            vkCmdDispatch(cb, static_cast<std::uint32_t>(std::min(maxGroups, groups - g)), 1, 1);
        }
    });
}

// transform_texel.comp: 8 points per invocation, read through a uniform texel buffer (rgba32f),
// written through an SSBO to a second buffer.
// texelStore: the output through a storage texel buffer (imageStore) too; ppi points per
// invocation (4, 8 or 16; texelStore only with 8); guard: the shader's bounds guard (without
// it, ppi 8 only, the buffers hold whole workgroups' points).
void BM_TexelExperiment(benchmark::State& state, std::int64_t n, bool texelStore, std::uint32_t ppi,
                        bool guard) {
    Context* ctx = context(false);
    if (!ctx) {
        state.SkipWithError("no Vulkan context");
        return;
    }
    const std::uint64_t unit = guard ? ppi : std::uint64_t(ppi) * ctx->workgroupSize();
    const std::uint64_t padded = (static_cast<std::uint64_t>(n) + unit - 1) / unit * unit;
    const std::uint64_t invocations = padded / ppi;
    const std::uint64_t groups = vqm::gpu::groupCount(invocations, ctx->workgroupSize());
    if (groups > ctx->maxGroupsPerDispatch() ||
        padded * 3 / 4 > ctx->limits().maxTexelBufferElements) {
        state.SkipWithError("too many points for one dispatch or one texel buffer");
        return;
    }
    Buffer* params = affineParams(*ctx);
    Buffer* in = pointBuffer(*ctx, 0, padded, VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT);
    Buffer* out = pointBuffer(
        *ctx, 1, padded,
        texelStore ? VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT : VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    auto layout = ComputeLayout::create(
        *ctx,
        {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
         texelStore ? VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
         VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER},
        sizeof(std::uint32_t));
    if (!params || !in || !out || !layout) {
        state.SkipWithError("cannot create the experiment's buffers or layout");
        return;
    }
    const std::span<const std::uint32_t> spirv =
        texelStore  ? std::span<const std::uint32_t>(k_transform_texel_s1_p8_g1)
        : !guard    ? std::span<const std::uint32_t>(k_transform_texel_s0_p8_g0)
        : ppi == 4  ? std::span<const std::uint32_t>(k_transform_texel_s0_p4_g1)
        : ppi == 16 ? std::span<const std::uint32_t>(k_transform_texel_s0_p16_g1)
                    : std::span<const std::uint32_t>(k_transform_texel_s0_p8_g1);
    auto pipe = ComputePipeline::create(*ctx, *layout, spirv, {});
    auto sets = DescriptorSets::create(*ctx, *layout, 1);
    if (!pipe || !sets) {
        state.SkipWithError("cannot create the experiment's pipeline");
        return;
    }
    VkBufferView views[2] = {VK_NULL_HANDLE, VK_NULL_HANDLE};  // in, out (texelStore)
    for (int v = 0; v < (texelStore ? 2 : 1); ++v) {
        VkBufferViewCreateInfo vi{};
        vi.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
        vi.buffer = (v == 0 ? in : out)->handle();
        vi.format = VK_FORMAT_R32G32B32A32_SFLOAT;
        vi.range = VK_WHOLE_SIZE;
        if (vkCreateBufferView(ctx->device(), &vi, nullptr, &views[v]) != VK_SUCCESS) {
            state.SkipWithError("vkCreateBufferView failed");
            return;
        }
    }
    sets->write(0, {{params->handle()}});  // binding 0; 1 and 2 below
    VkDescriptorBufferInfo outInfo{out->handle(), 0, VK_WHOLE_SIZE};
    VkWriteDescriptorSet w[2]{};
    for (std::uint32_t b = 1; b <= 2; ++b) {
        VkWriteDescriptorSet& x = w[b - 1];
        x.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        x.dstSet = (*sets)[0];
        x.dstBinding = b;
        x.descriptorCount = 1;
        x.descriptorType = b == 2       ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                           : texelStore ? VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER
                                        : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        if (b == 2)
            x.pTexelBufferView = &views[0];
        else if (texelStore)
            x.pTexelBufferView = &views[1];
        else
            x.pBufferInfo = &outInfo;
    }
    vkUpdateDescriptorSets(ctx->device(), 2, w, 0, nullptr);
    const auto count = static_cast<std::uint32_t>(padded);
    timeExperiment(state, *ctx, n, [&](VkCommandBuffer cb) {
        pipe->bind(cb, *layout, (*sets)[0]);
        layout->push(cb, count);
        vkCmdDispatch(cb, static_cast<std::uint32_t>(groups), 1, 1);
    });
    // The first points against the CPU's affine rows (out of place: one transform each).
    const float* got = reinterpret_cast<const float*>(out->mapped());
    const float* src = inputs().data.get();
    const vqm::Mat4<float> m = vqm::toMatrix(benchTransform());
    for (std::size_t i = 0; i < 64 && i < static_cast<std::size_t>(n); ++i)
        for (int r = 0; r < 3; ++r) {
            const float want = m[0][r] * src[3 * i] + m[1][r] * src[3 * i + 1] +
                               m[2][r] * src[3 * i + 2] + m[3][r];
            if (std::fabs(got[3 * i + r] - want) > 1e-3f * (1.0f + std::fabs(want)))
                state.SkipWithError("the texel experiment's output is wrong");
        }
    for (VkBufferView v : views)
        if (v != VK_NULL_HANDLE) vkDestroyBufferView(ctx->device(), v, nullptr);
}
#endif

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
    vqm::LocalToModelJob<float> job;
    job.parents = h.parents;
    job.levels = &h.levels;
    job.instances = kInstances;
    job.locals = h.locals;
    job.models = h.models;
    if (auto s = vqm::gpu::run(*ctx, job); !s) {
        state.SkipWithError(s.error().message.c_str());
        return;
    }
    for (auto _ : state) {
        if (auto s = vqm::gpu::run(*ctx, job); !s) {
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

#if VQM_BENCH_UNIFORM_EXPERIMENT
    for (std::int64_t m : sizes)
        for (std::uint32_t quads : {8u, 16u})
            reg("gpu_transform/kernel/packed/affine/uniform_p" + std::to_string(4 * quads) + "/" +
                    std::to_string(m) + "M",
                BM_UniformExperiment, m * kM, quads)
                ->UseManualTime();
    for (std::int64_t m : sizes)
        for (auto [texelStore, ppi, guard] :
             {std::tuple{false, 8u, true}, std::tuple{true, 8u, true}, std::tuple{false, 4u, true},
              std::tuple{false, 16u, true}, std::tuple{false, 8u, false}})
            reg(std::string("gpu_transform/kernel/packed/affine/") +
                    (texelStore ? "texel_io_ppi"
                     : guard    ? "texel_in_ppi"
                                : "texel_in_noguard_ppi") +
                    std::to_string(ppi) + "/" + std::to_string(m) + "M",
                BM_TexelExperiment, m * kM, texelStore, ppi, guard)
                ->UseManualTime();
#endif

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
