// Skinning benchmarks: 1,000 instances of CesiumMan (3,273 vertices, 19 joints, 4 influences a
// vertex, positions and normals), each posed at its own time of the model's clip (engineer 5B's
// glTF loader and CPU posing, vqm/gltf; done once, outside the timed loops).
//
//   GpuSkin            vqm::gpu::skinInto on a SkinnedMesh uploaded once, into device buffers
//                      created once: palette (one per joint per instance) + skinning, timed by
//                      the device's timestamps (manual time); wall_s holds the whole call
//                      (packing and uploading the joint globals, submission, wait).
//   GpuPoseAndSkin     vqm::gpu::poseAndSkinInto from the sampled local transforms of every node:
//                      hierarchy, palette and skinning in one submission (manual time).
//   GpuRecordPoseAndSkin/K   vqm::gpu::SkinRecorder::recordPoseAndSkin of K instances (the
//                      1,000 scene's locals repeated) into a command buffer, three frames in
//                      flight: the row's time is the host time of the record call alone (manual
//                      time) in the steady state (each slot's first frame, which creates its
//                      buffers and pipeline, is recorded once before and not timed), device_s
//                      the device time of the recorded work (timestamps).
//   GpuRecordMappedPoseAndSkin/K   the same frame with the locals written into the ring's mapped
//                      slot first (SkinRecorder::mapLocals, not timed) and recordMappedPoseAndSkin
//                      timed: the record call copies nothing per instance.
//   GpuPoseAndSkinAt/K the blocking poseAndSkinInto of the same K instances, beside it (manual
//                      time from the timestamps, wall_s the whole call).
//   CpuMatrixLbs        the loop engines use: per instance the 4x4 joint matrices global *
//                      inverseBind (glm::mat4), per vertex the weighted sum of the 4x4 matrices,
//                      position by it, normal by its 3x3 (no inverse transpose), renormalised.
//   CpuReference       vqm::makeSkinPalette<float> + vqm::SkinningJob<float> (inverse transpose
//                      for normals, weights over their sum), the oracle of the GPU job.
//
// CPU rows run on one thread. items/s are skinned vertices; bytes/s count what one vertex of one
// instance reads from the mesh (12 position + 12 normal + 16 joints + 16 weights) and writes (24).
#include <benchmark/benchmark.h>

#include <chrono>

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bench_context.hpp"
#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/skinning.hpp"
#include "vqm/skinning.hpp"
#include "vqm/vqm.hpp"

namespace {

constexpr std::size_t kInstances = 1000;
constexpr std::int64_t kBytesPerVertex = 12 + 12 + 16 + 16 + 24;

struct Scene {
    std::vector<glm::vec3> positions, normals;
    std::vector<std::uint32_t> joints;
    std::vector<float> weights;
    std::uint32_t influences = 4;
    std::size_t vertexCount = 0, jointCount = 0;
    std::vector<vqm::Mat4<float>> inverseBinds;
    std::vector<vqm::VQM> globals;  // kInstances x jointCount
    // For posing on the device: the node tree, the skin's joint nodes, every node's local
    // transform per instance (kInstances x nodes).
    std::vector<std::int32_t> parents;
    std::vector<std::uint32_t> jointNodes;
    std::vector<vqm::VQM> locals;

    vqm::SkinnedMeshView view() const {
        return {vertexCount, positions, normals, {}, influences, joints, weights};
    }
};

// CesiumMan from tests/data, each instance at its own time of clip 0 (looped).
const Scene* scene() {
    static std::optional<Scene> s = []() -> std::optional<Scene> {
        auto model = vqm::gltf::load(std::string(VQM_SOURCE_DIR) + "/tests/data/CesiumMan.glb");
        if (!model || model->primitives.empty() || model->animations.empty()) {
            std::fprintf(stderr, "cannot load CesiumMan: %s\n",
                         model ? "no skinned primitive or clip" : model.error().message.c_str());
            return std::nullopt;
        }
        const vqm::gltf::SkinnedPrimitive& p = model->primitives[0];
        Scene sc;
        sc.positions = p.positions;
        sc.normals = p.normals;
        sc.joints = p.joints;
        sc.weights = p.weights;
        sc.influences = p.influencesPerVertex;
        sc.vertexCount = p.vertexCount;
        sc.inverseBinds = model->skins[p.skin].inverseBindMatricesFloat;
        sc.jointCount = sc.inverseBinds.size();
        std::vector<vqm::VQMd> g(sc.jointCount);
        for (std::size_t i = 0; i < kInstances; ++i) {
            auto pose =
                vqm::gltf::poseNodes(*model, {0, 0.00173 * double(i)}, vqm::gltf::TimeMode::loop);
            if (!pose ||
                !vqm::gltf::gatherJointGlobals<double>(*model, p.skin, pose->models, 1, g)) {
                std::fprintf(stderr, "cannot pose CesiumMan\n");
                return std::nullopt;
            }
            for (const auto& t : g) sc.globals.push_back(t.cast<float>());
        }
        sc.parents = model->parents();
        for (const std::int32_t n : model->skins[p.skin].joints)
            sc.jointNodes.push_back(static_cast<std::uint32_t>(n));
        std::vector<vqm::gltf::PoseRequest> requests;
        for (std::size_t i = 0; i < kInstances; ++i) requests.push_back({0, 0.00173 * double(i)});
        sc.locals.resize(kInstances * model->nodes.size());
        if (!vqm::gltf::sampleLocals(*model, requests, vqm::gltf::TimeMode::loop, sc.locals)) {
            std::fprintf(stderr, "cannot sample CesiumMan\n");
            return std::nullopt;
        }
        return sc;
    }();
    return s ? &*s : nullptr;
}

void setCounts(benchmark::State& state, const Scene& s) {
    const auto vertices = static_cast<std::int64_t>(s.vertexCount * kInstances);
    state.SetItemsProcessed(state.iterations() * vertices);
    state.SetBytesProcessed(state.iterations() * vertices * kBytesPerVertex);
    state.counters["vertices"] = static_cast<double>(vertices);
}

// The timed loop of the GPU rows: manual time from the device's timestamps (the wall time where
// the queue has none), wall_s the whole call.
template <typename Run>
void timeGpuRuns(benchmark::State& state, const vqm::gpu::Context& ctx, const Scene& s, Run run) {
    double wall = 0;
    for (auto _ : state) {
        if (auto st = run(); !st) {
            state.SkipWithError(st.error().message.c_str());
            return;
        }
        const auto& rs = ctx.lastRunStats();
        state.SetIterationTime(rs.timed ? rs.kernelSeconds : rs.wallSeconds);
        wall += rs.wallSeconds;
    }
    setCounts(state, s);
    state.counters["wall_s"] = benchmark::Counter(wall, benchmark::Counter::kAvgIterations);
    state.SetLabel(ctx.deviceInfo().name);
}

// What both GPU rows run on: the scene, the mesh uploaded once and target buffers created once
// (one vqm::gpu::skin call), reused by every run; nothing (the row skipped with the reason) where
// one is missing.
struct GpuScene {
    const Scene* scene = nullptr;
    vqm::gpu::Context* ctx = nullptr;
    vqm::gpu::SkinnedMesh mesh;
    vqm::gpu::SkinnedBuffers out;
    vqm::gpu::SkinTargets targets;
};
std::optional<GpuScene> gpuScene(benchmark::State& state) {
    GpuScene g;
    g.scene = scene();
    g.ctx = vqm::bench::defaultContext();
    if (g.scene == nullptr || g.ctx == nullptr) {
        state.SkipWithError("no CesiumMan or no Vulkan device");
        return std::nullopt;
    }
    auto mesh = vqm::gpu::SkinnedMesh::create(*g.ctx, g.scene->view(), g.scene->inverseBinds);
    if (!mesh) {
        state.SkipWithError(mesh.error().message.c_str());
        return std::nullopt;
    }
    g.mesh = std::move(*mesh);
    auto out = vqm::gpu::skin(*g.ctx, g.mesh, g.scene->globals, kInstances);
    if (!out) {
        state.SkipWithError(out.error().message.c_str());
        return std::nullopt;
    }
    g.out = std::move(*out);
    g.targets = {{g.out.positions.handle(), 0}, {g.out.normals.handle(), 0}, {}};
    return g;
}

void BM_GpuSkin(benchmark::State& state) {
    auto g = gpuScene(state);
    if (!g) return;
    timeGpuRuns(state, *g->ctx, *g->scene, [&] {
        return vqm::gpu::skinInto(*g->ctx, g->mesh, g->scene->globals, kInstances, g->targets);
    });
}

// Posing (the model's whole node tree, by levels), palette and skinning in one submission from
// the sampled local transforms.
void BM_GpuPoseAndSkin(benchmark::State& state) {
    auto g = gpuScene(state);
    if (!g) return;
    const Scene* s = g->scene;
    auto skeleton = vqm::gpu::SkinSkeleton::create(*g->ctx, s->parents, s->jointNodes);
    if (!skeleton) {
        state.SkipWithError(skeleton.error().message.c_str());
        return;
    }
    timeGpuRuns(state, *g->ctx, *s, [&] {
        return vqm::gpu::poseAndSkinInto(*g->ctx, g->mesh, *skeleton, s->locals, kInstances,
                                         g->targets);
    });
    state.counters["nodes"] = static_cast<double>(s->parents.size());
}

// K instances for the rows at K: the mesh, targets of K instances and the scene's locals
// repeated to K instances (nothing where one is missing).
struct ScaledScene {
    std::optional<GpuScene> g;
    std::optional<vqm::gpu::SkinSkeleton> skeleton;
    std::vector<vqm::VQM> locals;
    std::size_t instances = 0;
};
std::optional<ScaledScene> scaledScene(benchmark::State& state) {
    ScaledScene sc;
    sc.g = gpuScene(state);
    if (!sc.g) return std::nullopt;
    const Scene& s = *sc.g->scene;
    sc.instances = static_cast<std::size_t>(state.range(0));
    auto out = vqm::gpu::skin(*sc.g->ctx, sc.g->mesh,
                              std::vector<vqm::VQM>(s.jointCount * sc.instances), sc.instances);
    auto skeleton = vqm::gpu::SkinSkeleton::create(*sc.g->ctx, s.parents, s.jointNodes);
    if (!out || !skeleton) {
        state.SkipWithError(!out ? out.error().message.c_str() : skeleton.error().message.c_str());
        return std::nullopt;
    }
    sc.g->out = std::move(*out);
    sc.g->targets = {{sc.g->out.positions.handle(), 0}, {sc.g->out.normals.handle(), 0}, {}};
    sc.skeleton.emplace(std::move(*skeleton));
    for (std::size_t i = 0; i < sc.instances; i += kInstances)
        sc.locals.insert(
            sc.locals.end(), s.locals.begin(),
            s.locals.begin() + s.parents.size() * std::min(kInstances, sc.instances - i));
    return sc;
}

void setScaledCounts(benchmark::State& state, const ScaledScene& sc) {
    const auto vertices = static_cast<std::int64_t>(sc.g->scene->vertexCount * sc.instances);
    state.SetItemsProcessed(state.iterations() * vertices);
    state.counters["vertices"] = static_cast<double>(vertices);
    state.SetLabel(sc.g->ctx->deviceInfo().name);
}

// One frame recorded as an engine would (its command buffer, its submission), three in flight.
// With `mapped`, the locals are written into the ring's mapped slot first (mapLocals, outside
// the timed call, as an engine's sampler writes them) and recordMappedPoseAndSkin is timed.
void recordPoseAndSkinRows(benchmark::State& state, bool mapped) {
    auto sc = scaledScene(state);
    if (!sc) return;
    vqm::gpu::Context& ctx = *sc->g->ctx;
    constexpr std::uint32_t kFramesInFlight = 3;
    auto recorder = vqm::gpu::SkinRecorder::create(ctx, {kFramesInFlight, 1});
    auto sub = vqm::gpu::Submission::create(ctx);
    auto ts = vqm::gpu::TimestampQueries::create(ctx, 2);
    if (!recorder || !sub || !ts) {
        state.SkipWithError("cannot create the recorder, its submission or timestamps");
        return;
    }
    // Writes frame `frame`'s locals (mapped: into its slot, not timed) and records it; returns
    // the host time of the record call.
    const auto recordFrame = [&](VkCommandBuffer cb, std::uint64_t frame) -> vqm::Result<double> {
        if (mapped) {
            auto ring = recorder->mapLocals(frame, *sc->skeleton, sc->instances);
            if (!ring) return ring.error();
            for (std::size_t e = 0; e < ring->size(); ++e)
                (*ring)[e] = vqm::gpu::pack(sc->locals[e]);
        }
        const auto t0 = std::chrono::steady_clock::now();
        const vqm::Status st =
            mapped ? recorder->recordMappedPoseAndSkin(cb, frame, sc->g->mesh, *sc->skeleton,
                                                       sc->instances, sc->g->targets)
                   : recorder->recordPoseAndSkin(cb, frame, sc->g->mesh, *sc->skeleton, sc->locals,
                                                 sc->instances, sc->g->targets);
        const auto t1 = std::chrono::steady_clock::now();
        if (!st) return st.error();
        return std::chrono::duration<double>(t1 - t0).count();
    };
    // The steady state: the first frame of each slot creates its buffers, descriptor sets and
    // skinning pipeline (SkinRecorder's contract); those frames are recorded, not submitted
    // (begin() resets the command buffer), and not timed.
    std::uint64_t frame = 0;
    for (; frame < kFramesInFlight; ++frame) {
        auto cb = sub->begin();
        if (!cb || !recordFrame(*cb, frame)) {
            state.SkipWithError("warming the ring failed");
            return;
        }
    }
    double device = 0;
    for (auto _ : state) {
        auto cb = sub->begin();
        if (!cb) {
            state.SkipWithError(cb.error().message.c_str());
            return;
        }
        ts->reset(*cb, 0, 2);
        ts->write(*cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
        auto recorded = recordFrame(*cb, frame++);
        ts->write(*cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
        if (!recorded || !sub->submit() || !sub->wait()) {
            state.SkipWithError("recording or submitting failed");
            return;
        }
        state.SetIterationTime(*recorded);
        if (auto t = ts->elapsedSeconds(0, 1)) device += *t;
    }
    setScaledCounts(state, *sc);
    state.counters["device_s"] = benchmark::Counter(device, benchmark::Counter::kAvgIterations);
}

void BM_GpuRecordPoseAndSkin(benchmark::State& state) {
    recordPoseAndSkinRows(state, false);
}
void BM_GpuRecordMappedPoseAndSkin(benchmark::State& state) {
    recordPoseAndSkinRows(state, true);
}

void BM_GpuPoseAndSkinAt(benchmark::State& state) {
    auto sc = scaledScene(state);
    if (!sc) return;
    vqm::gpu::Context& ctx = *sc->g->ctx;
    double wall = 0;
    for (auto _ : state) {
        if (auto st = vqm::gpu::poseAndSkinInto(ctx, sc->g->mesh, *sc->skeleton, sc->locals,
                                                sc->instances, sc->g->targets);
            !st) {
            state.SkipWithError(st.error().message.c_str());
            return;
        }
        const auto& rs = ctx.lastRunStats();
        state.SetIterationTime(rs.timed ? rs.kernelSeconds : rs.wallSeconds);
        wall += rs.wallSeconds;
    }
    setScaledCounts(state, *sc);
    state.counters["wall_s"] = benchmark::Counter(wall, benchmark::Counter::kAvgIterations);
}

void BM_CpuMatrixLbs(benchmark::State& state) {
    const Scene* s = scene();
    if (s == nullptr) {
        state.SkipWithError("no CesiumMan");
        return;
    }
    const std::size_t V = s->vertexCount, J = s->jointCount, K = s->influences;
    std::vector<glm::mat4> palette(J);
    std::vector<glm::vec3> positions(V * kInstances), normals(V * kInstances);
    for (auto _ : state) {
        for (std::size_t i = 0; i < kInstances; ++i) {
            for (std::size_t j = 0; j < J; ++j)
                palette[j] = vqm::toMatrix(s->globals[i * J + j]) * s->inverseBinds[j];
            for (std::size_t v = 0; v < V; ++v) {
                glm::mat4 m(0.0f);
                for (std::size_t k = 0; k < K; ++k)
                    m += s->weights[v * K + k] * palette[s->joints[v * K + k]];
                positions[i * V + v] = glm::vec3(m * glm::vec4(s->positions[v], 1.0f));
                normals[i * V + v] = glm::normalize(glm::mat3(m) * s->normals[v]);
            }
        }
        benchmark::DoNotOptimize(positions.data());
        benchmark::DoNotOptimize(normals.data());
        benchmark::ClobberMemory();
    }
    setCounts(state, *s);
}

void BM_CpuReference(benchmark::State& state) {
    const Scene* s = scene();
    if (s == nullptr) {
        state.SkipWithError("no CesiumMan");
        return;
    }
    const std::size_t V = s->vertexCount, J = s->jointCount;
    std::vector<vqm::SkinPaletteStd430> palette(J * kInstances);
    std::vector<glm::vec3> positions(V * kInstances), normals(V * kInstances);
    const vqm::SkinningJob<float> job{s->view(), J, kInstances, palette, positions, normals, {}};
    for (auto _ : state) {
        if (!vqm::makeSkinPalette<float>(s->globals, s->inverseBinds, kInstances, palette) ||
            !job.run()) {
            state.SkipWithError("CPU reference failed");
            return;
        }
        benchmark::DoNotOptimize(positions.data());
        benchmark::ClobberMemory();
    }
    setCounts(state, *s);
}

}  // namespace

BENCHMARK(BM_GpuSkin)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GpuPoseAndSkin)->UseManualTime()->Unit(benchmark::kMillisecond);
// Three iterations: the record time is small, so a time goal would run the device for minutes.
BENCHMARK(BM_GpuRecordPoseAndSkin)
    ->Arg(1000)
    ->Arg(10000)
    ->Iterations(3)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GpuRecordMappedPoseAndSkin)
    ->Arg(1000)
    ->Arg(10000)
    ->Iterations(3)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GpuPoseAndSkinAt)
    ->Arg(1000)
    ->Arg(10000)
    ->Iterations(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CpuMatrixLbs)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CpuReference)->UseRealTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
