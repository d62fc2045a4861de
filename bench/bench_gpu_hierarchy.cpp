// GPU hierarchy benchmarks: vqm::gpu::run of a LocalToModelJob on the best Vulkan device (lavapipe
// in CI).
//
//   Tree     10,000 instances of one 64-joint random tree (7 levels), by levels and by pointer
//            jumping, and the CPU reference on the same input.
//   Chain    one 100,000-deep chain by pointer jumping (17 rounds); a 4,000-deep chain by levels
//            (one dispatch per level: its time per dispatch is the dispatch cost of the
//            strategy's cost model, host/gpu/src/local_to_model.cpp).
//
// GPU rows use manual time: the GPU time of the dispatches from timestamp queries
// (RunStats::kernelSeconds), so packing on the host and copies are left out; the wall_s counter
// holds the whole run(). items/s are joints; bytes/s count 80 bytes read and 80 written per joint
// and round (std430 transforms), the traffic a memcpy roofline of the same size would compare to.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "bench_context.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/hierarchy.hpp"
#include "vqm/jobs.hpp"
#include "vqm/vqm.hpp"

namespace {

using vqm::VQM;
using vqm::gpu::HierarchyStrategy;

struct Rng {
    std::uint64_t s = 0x9e3779b97f4a7c15ull;
    float uniform(float lo, float hi) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        return lo + (hi - lo) * static_cast<float>(s >> 40) * (1.0f / 16777216.0f);
    }
};

std::vector<VQM> locals(std::size_t n, Rng& rng) {
    std::vector<VQM> v;
    v.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        vqm::Mat3<float> M(1.0f);
        for (int c = 0; c < 3; ++c) M[c][c] = rng.uniform(0.999f, 1.001f);
        v.emplace_back(vqm::Vec3<float>(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)),
                       vqm::quatWXYZ(1.0f, rng.uniform(-0.01f, 0.01f), rng.uniform(-0.01f, 0.01f),
                                     rng.uniform(-0.01f, 0.01f)),
                       M);
    }
    return v;
}

std::vector<std::int32_t> tree64(Rng& rng) {
    std::vector<std::int32_t> p(64);
    p[0] = -1;
    for (std::size_t j = 1; j < p.size(); ++j)
        p[j] = static_cast<std::int32_t>(rng.uniform(0.0f, static_cast<float>(j)));
    return p;
}

std::vector<std::int32_t> chain(std::size_t n) {
    std::vector<std::int32_t> p(n);
    for (std::size_t j = 0; j < n; ++j) p[j] = static_cast<std::int32_t>(j) - 1;
    return p;
}

void runGpu(benchmark::State& state, const std::vector<std::int32_t>& parents,
            std::size_t instances, HierarchyStrategy strategy) {
    vqm::gpu::Context* ctx = vqm::bench::defaultContext();
    if (ctx == nullptr) {
        state.SkipWithError("no Vulkan device");
        return;
    }
    Rng rng;
    const auto in = locals(parents.size() * instances, rng);
    std::vector<VQM> out(in.size());
    const auto lv = vqm::analyzeHierarchy(parents).value();
    const vqm::LocalToModelJob<float> job{parents, &lv, instances, in, out};
    double wall = 0.0, kernel = 0.0;
    std::size_t dispatches = 0, rounds = 0;
    for (auto _ : state) {
        if (auto s = vqm::gpu::run(*ctx, job, {strategy}); !s) {
            state.SkipWithError(s.error().message.c_str());
            return;
        }
        const auto& st = ctx->lastRunStats();
        state.SetIterationTime(st.timed ? st.kernelSeconds : st.wallSeconds);
        wall += st.wallSeconds;
        kernel += st.kernelSeconds;
        dispatches = st.dispatches;
    }
    const bool jump = strategy == HierarchyStrategy::pointerJumping;
    rounds = jump ? vqm::gpu::pointerJumpingRounds(lv.levelCount()) : 1;
    const auto joints = static_cast<std::int64_t>(in.size());
    state.SetItemsProcessed(state.iterations() * joints);
    state.SetBytesProcessed(state.iterations() * joints * 160 * static_cast<std::int64_t>(rounds));
    state.counters["dispatches"] = static_cast<double>(dispatches);
    state.counters["wall_s"] = benchmark::Counter(wall, benchmark::Counter::kAvgIterations);
    const double iterations = static_cast<double>(state.iterations());
    state.counters["us_per_dispatch"] =
        dispatches == 0 ? 0.0 : 1e6 * kernel / iterations / static_cast<double>(dispatches);
}

void BM_GpuTreeLevels(benchmark::State& state) {
    Rng rng;
    runGpu(state, tree64(rng), 10'000, HierarchyStrategy::levels);
}
void BM_GpuTreeJumping(benchmark::State& state) {
    Rng rng;
    runGpu(state, tree64(rng), 10'000, HierarchyStrategy::pointerJumping);
}
void BM_CpuTreeReference(benchmark::State& state) {
    Rng rng;
    const auto parents = tree64(rng);
    const auto in = locals(parents.size() * 10'000, rng);
    std::vector<VQM> out(in.size());
    const auto lv = vqm::analyzeHierarchy(parents).value();
    for (auto _ : state) {
        if (!vqm::LocalToModelJob<float>{parents, &lv, 10'000, in, out}.run())
            state.SkipWithError("CPU job failed");
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(in.size()));
}
void BM_GpuChain100kJumping(benchmark::State& state) {
    runGpu(state, chain(100'000), 1, HierarchyStrategy::pointerJumping);
}
void BM_GpuChain4kLevels(benchmark::State& state) {
    runGpu(state, chain(4'000), 1, HierarchyStrategy::levels);
}

}  // namespace

BENCHMARK(BM_GpuTreeLevels)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GpuTreeJumping)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CpuTreeReference)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GpuChain100kJumping)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GpuChain4kLevels)->UseManualTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
