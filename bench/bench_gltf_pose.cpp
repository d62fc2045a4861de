// Posing glTF skeletons: 10,000 CesiumMan instances (22 nodes, 19 joints), each at its own time of
// the model's clip. The steps of vqm::gltf::poseNodesGpu measured apart and together:
//
//   Sample        vqm::gltf::sampleLocals (CPU, float): every channel of every instance
//   GpuHierarchy  vqm::gpu::run of a LocalToModelJob on the sampled locals; manual time = the GPU
//   time of
//                 the dispatches (timestamps), wall_s the whole run() with copies
//   CpuHierarchy  vqm::LocalToModelJob<float>, the CPU reference, on the same locals
//   GpuPose       poseNodesGpu end to end (sampling + the device run), wall time
//
// items/s are nodes posed (instances x 22), by wall time except GpuHierarchy (GPU time).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "vqm/gltf/gpu_pose.hpp"
#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/jobs.hpp"

namespace {

constexpr std::size_t kInstances = 10'000;

struct Setup {
    vqm::gltf::Model model;
    std::vector<vqm::gltf::PoseRequest> requests;
    std::vector<std::int32_t> parents;
    std::vector<vqm::VQM> locals, models;
    std::unique_ptr<vqm::gpu::Context> context;
    std::string error;
};

Setup& setup() {
    static Setup s = [] {
        Setup r;
        auto m = vqm::gltf::load(std::string(VQM_SOURCE_DIR) + "/tests/data/CesiumMan.glb");
        if (!m) {
            r.error = m.error().message;
            return r;
        }
        r.model = std::move(*m);
        for (std::size_t i = 0; i < kInstances; ++i)
            r.requests.push_back({0, 0.000731 * static_cast<double>(i)});
        r.parents = r.model.parents();
        r.locals.resize(kInstances * r.model.nodes.size());
        r.models.resize(r.locals.size());
        if (auto st =
                vqm::gltf::sampleLocals(r.model, r.requests, vqm::gltf::TimeMode::loop, r.locals);
            !st)
            r.error = st.error().message;
        auto c = vqm::gpu::Context::create({});
        if (c) r.context = std::make_unique<vqm::gpu::Context>(std::move(*c));
        return r;
    }();
    return s;
}

void nodesPosed(benchmark::State& state) {
    state.SetItemsProcessed(state.iterations() *
                            static_cast<std::int64_t>(kInstances * setup().model.nodes.size()));
}

void BM_Sample(benchmark::State& state) {
    Setup& s = setup();
    if (!s.error.empty()) return state.SkipWithError(s.error.c_str());
    for (auto _ : state)
        if (!vqm::gltf::sampleLocals(s.model, s.requests, vqm::gltf::TimeMode::loop, s.locals))
            return state.SkipWithError("sampling failed");
    nodesPosed(state);
}

void BM_GpuHierarchy(benchmark::State& state) {
    Setup& s = setup();
    if (!s.error.empty() || !s.context) return state.SkipWithError("no model or no Vulkan device");
    const vqm::LocalToModelJob<float> job{s.parents, nullptr, kInstances, s.locals, s.models};
    double wall = 0;
    for (auto _ : state) {
        if (!vqm::gpu::run(*s.context, job)) return state.SkipWithError("GPU run failed");
        const auto& st = s.context->lastRunStats();
        state.SetIterationTime(st.timed ? st.kernelSeconds : st.wallSeconds);
        wall += st.wallSeconds;
    }
    state.counters["wall_s"] = benchmark::Counter(wall, benchmark::Counter::kAvgIterations);
    nodesPosed(state);
}

void BM_CpuHierarchy(benchmark::State& state) {
    Setup& s = setup();
    if (!s.error.empty()) return state.SkipWithError(s.error.c_str());
    const vqm::LocalToModelJob<float> job{s.parents, nullptr, kInstances, s.locals, s.models};
    for (auto _ : state) {
        if (!job.run()) return state.SkipWithError("CPU run failed");
        benchmark::DoNotOptimize(s.models.data());
    }
    nodesPosed(state);
}

void BM_GpuPose(benchmark::State& state) {
    Setup& s = setup();
    if (!s.error.empty() || !s.context) return state.SkipWithError("no model or no Vulkan device");
    for (auto _ : state)
        if (!vqm::gltf::poseNodesGpu(*s.context, s.model, s.requests, vqm::gltf::TimeMode::loop,
                                     s.locals, s.models))
            return state.SkipWithError("GPU pose failed");
    nodesPosed(state);
}

}  // namespace

BENCHMARK(BM_Sample)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GpuHierarchy)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CpuHierarchy)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GpuPose)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
