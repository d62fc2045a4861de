// vqm_gltf on the Vulkan device (Mesa lavapipe in CI) with the validation layer on: poses of
// every clip of the sample models by gpu::run of a LocalToModelJob against job.run() and the
// double reference, skinned vertices by gpu::run of a SkinningJob against job.run(), and 1,000
// CesiumMan instances at different times posed and skinned, each step in one submission. Any
// validation message, or a missing device, fails (never skips).
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gltf/gpu_pose.hpp"
#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/gpu/skinning.hpp"
#include "vqm/jobs.hpp"
#include "vqm/skinning.hpp"
#include "vqm_gpu_test_support.hpp"

namespace {

using namespace vqm;

std::string dataPath(const char* name) {
    return std::string(VQM_SOURCE_DIR) + "/tests/data/" + name;
}

const char* kFiles[] = {"RiggedSimple.glb", "RiggedFigure.glb", "CesiumMan.glb", "Fox.glb"};

class gltf_gpu : public test::gpu::GpuTest {};

// Requests at several times of every clip (and the rest pose), before, inside and after each.
std::vector<gltf::PoseRequest> requestsFor(const gltf::Model& m) {
    std::vector<gltf::PoseRequest> r{{-1, 0.0}};
    for (std::size_t a = 0; a < m.animations.size(); ++a) {
        const auto& clip = m.animations[a];
        for (double f : {-0.2, 0.0, 0.1, 0.33, 0.5, 0.71, 0.95, 1.0, 1.4})
            r.push_back({static_cast<std::int32_t>(a), clip.start + f * (clip.end - clip.start)});
    }
    return r;
}

double maxAbs(const Mat4<double>& a) {
    double r = 1;
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) r = std::max(r, std::abs(a[c][k]));
    return r;
}
double matrixError(const Mat4<double>& a, const Mat4<double>& b) {
    double r = 0;
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) r = std::max(r, std::abs(a[c][k] - b[c][k]));
    return r / maxAbs(b);
}

TEST_F(gltf_gpu, PosesOfEveryClipMatchTheCpuTwinAndTheDoubleReference) {
    gpu::Context& context = open();
    for (const char* file : kFiles) {
        SCOPED_TRACE(file);
        const gltf::Model m = gltf::load(dataPath(file)).value();
        const auto requests = requestsFor(m);
        const std::size_t n = m.nodes.size();
        std::vector<VQM> locals(requests.size() * n), models(locals.size());
        ASSERT_TRUE(
            gltf::poseNodesGpu(context, m, requests, gltf::TimeMode::clamp, locals, models));
        EXPECT_EQ(context.lastRunStats().submissions, 1u);
        // The CPU twin on the same float locals.
        const auto parents = m.parents();
        std::vector<VQM> cpu(locals.size());
        LocalToModelJob<float> twin{parents, nullptr, requests.size(), locals, cpu};
        ASSERT_TRUE(twin.run());
        double worstTwin = 0, worstDouble = 0;
        for (std::size_t i = 0; i < requests.size(); ++i) {
            auto ref = gltf::poseNodes(m, requests[i], gltf::TimeMode::clamp);
            ASSERT_TRUE(ref);
            for (std::size_t k = 0; k < n; ++k) {
                const Mat4<double> g = Mat4<double>(models[i * n + k].toMatrix());
                worstTwin =
                    std::max(worstTwin, matrixError(g, Mat4<double>(cpu[i * n + k].toMatrix())));
                worstDouble = std::max(worstDouble, matrixError(g, ref->models[k].toMatrix()));
            }
        }
        // Float chains of at most 9 joints: a few hundred eps at most.
        EXPECT_LT(worstTwin, 1e-5);
        EXPECT_LT(worstDouble, 2e-5);
    }
}

// Posing and skinning `requests` on the device, against the CPU reference on the same poses.
void skinAndCompare(gpu::Context& context, const gltf::Model& m,
                    const std::vector<gltf::PoseRequest>& requests, gltf::TimeMode mode) {
    const std::size_t n = m.nodes.size(), count = requests.size();
    std::vector<VQM> locals(count * n), models(locals.size());
    ASSERT_TRUE(gltf::poseNodesGpu(context, m, requests, mode, locals, models));
    EXPECT_EQ(context.lastRunStats().submissions, 1u);
    for (const auto& p : m.primitives) {
        const auto& skin = m.skins[std::size_t(p.skin)];
        const std::size_t J = skin.joints.size(), V = p.vertexCount;
        std::vector<VQM> globals(J * count);
        ASSERT_TRUE(gltf::gatherJointGlobals<float>(m, p.skin, models, count, globals));
        std::vector<glm::vec3> gpuPos(V * count), gpuNrm(p.normals.empty() ? 0 : V * count);
        SkinningJob<float> job;
        job.mesh = p.view();
        job.jointCount = J;
        job.instances = count;
        job.positions = gpuPos;
        job.normals = gpuNrm;
        job.jointGlobals = globals;
        job.inverseBindMatrices = skin.inverseBindMatricesFloat;
        const Status s = gpu::run(context, job);
        ASSERT_TRUE(s) << s.error().message;
        EXPECT_EQ(context.lastRunStats().submissions, 1u);

        std::vector<SkinPaletteStd430> palette(J * count);
        ASSERT_TRUE(makeSkinPalette<float>(
            globals, std::span<const Mat4<float>>(skin.inverseBindMatricesFloat), count, palette));
        std::vector<glm::vec3> cpuPos(gpuPos.size()), cpuNrm(gpuNrm.size());
        SkinningJob<float> cpu{p.view(), J, count, palette, cpuPos, cpuNrm, {}};
        ASSERT_TRUE(cpu.run());
        double scale = 1;
        for (const auto& q : cpuPos) scale = std::max(scale, double(glm::length(q)));
        double worst = 0, worstN = 0;
        for (std::size_t v = 0; v < gpuPos.size(); ++v)
            worst = std::max(worst, double(glm::length(gpuPos[v] - cpuPos[v])));
        for (std::size_t v = 0; v < gpuNrm.size(); ++v)
            worstN = std::max(worstN, double(glm::length(gpuNrm[v] - cpuNrm[v])));
        EXPECT_LT(worst, 1e-5 * scale);
        EXPECT_LT(worstN, 1e-4);
        // Different times give different meshes (the comparison is not between two copies of
        // one pose).
        if (count > 1) {
            double spread = 0;
            for (std::size_t i = 1; i < count; ++i)
                for (std::size_t v = 0; v < V; ++v)
                    spread = std::max(spread, double(glm::length(gpuPos[v] - gpuPos[i * V + v])));
            EXPECT_GT(spread, 1e-3 * scale);
        }
    }
}

TEST_F(gltf_gpu, SkinnedVerticesMatchTheCpuAtSeveralTimesOfEveryClip) {
    gpu::Context& context = open();
    for (const char* file : kFiles) {
        SCOPED_TRACE(file);
        const gltf::Model m = gltf::load(dataPath(file)).value();
        std::vector<gltf::PoseRequest> requests;
        for (const auto& r : requestsFor(m))
            if (r.animation >= 0) requests.push_back(r);
        skinAndCompare(context, m, requests, gltf::TimeMode::clamp);
    }
}

TEST_F(gltf_gpu, ThousandCesiumManInstancesPosedAndSkinnedInOneSubmissionEach) {
    gpu::Context& context = open();
    const gltf::Model m = gltf::load(dataPath("CesiumMan.glb")).value();
    std::vector<gltf::PoseRequest> requests(1000);
    for (std::size_t i = 0; i < requests.size(); ++i) requests[i] = {0, 0.0021 * double(i)};
    skinAndCompare(context, m, requests, gltf::TimeMode::loop);
}

}  // namespace
