// Tests for vqm/gpu/skinning.hpp: the GPU skinning job (palette on the device, then linear blend
// skinning) against the CPU reference vqm::SkinningJob<float> and the double 4x4 oracle of the
// glTF formulas, on the direct and the staged path; chunking under tiny binding and dispatch
// limits; the device-resident API into a caller-owned VkBuffer at unaligned offsets and into
// returned buffers; 1,000 instances of a 3,273-vertex 19-joint mesh in one submission; every
// refusal. The fixture fails any test on any validation message.
//
// Tolerances (float error analysis, vqm_skinning_test_support.hpp): each float implementation is
// within c eps sum_k w_k (|G_k| |B_k| |(p, 1)|) of the exact position (c = 64: palette entries
// rounded once, toMatrix, the 4x4 product, the blend of <= 8 terms and the dot products each add
// a few eps of the sum of absolute values of their terms), and normals add the joint matrix's
// condition number (the inverse) and divide by the length before normalisation. GPU and CPU are
// each within that bound of the oracle, so they differ by at most twice it.
#include <cstdint>
#include <cstring>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/gpu/skinning.hpp"
#include "vqm/skinning.hpp"
#include "vqm_gpu_test_support.hpp"
#include "vqm_skinning_test_support.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test::gpu {
namespace {

using vqm::gpu::Buffer;
using vqm::gpu::Context;
using vqm::gpu::MemoryUse;

struct Outputs {
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::vec4> tangents;
    Outputs(std::size_t n, bool withNormals = true, bool withTangents = true)
        : positions(n, glm::vec3(-3)),
          normals(withNormals ? n : 0, glm::vec3(-3)),
          tangents(withTangents ? n : 0, glm::vec4(-3)) {}
};

struct Scene {
    TestSkinMesh mesh;
    TestSkinPose<float> pose;
    std::size_t joints = 0, instances = 0;
    std::vector<SkinPaletteStd430> palette;  // the CPU palette (makeSkinPalette<float>)
};

Scene randomScene(std::uint64_t seed, std::size_t V, std::uint32_t K, std::size_t J,
                  std::size_t I) {
    Random rng(seed);
    Scene s;
    s.mesh = randomSkinMesh(rng, V, K, J);
    s.pose = randomSkinPose<float>(rng, J, I);
    s.joints = J;
    s.instances = I;
    s.palette.resize(J * I);
    EXPECT_TRUE(makeSkinPalette<float>(s.pose.globals, s.pose.inverseBinds, I, s.palette).ok());
    return s;
}

SkinningJob<float> gpuJob(const Scene& s, Outputs& out, bool devicePalette) {
    SkinningJob<float> job;
    job.mesh = s.mesh.view();
    job.jointCount = s.joints;
    job.instances = s.instances;
    if (devicePalette) {
        job.jointGlobals = s.pose.globals;
        job.inverseBindMatrices = s.pose.inverseBinds;
    } else {
        job.palette = s.palette;
    }
    job.positions = out.positions;
    job.normals = out.normals;
    job.tangents = out.tangents;
    return job;
}

Outputs cpuReference(const Scene& s, bool withNormals = true, bool withTangents = true) {
    Outputs out(s.mesh.vertexCount * s.instances, withNormals, withTangents);
    SkinningJob<float> job{s.mesh.view(), s.joints,    s.instances, s.palette,
                           out.positions, out.normals, out.tangents};
    const Status st = job.run();
    EXPECT_TRUE(st.ok()) << (st.ok() ? "" : st.error().message);
    return out;
}

// GPU output against the oracle (its bound) and the CPU reference (twice the bound), for every
// `step`-th instance.
void expectMatches(const Scene& s, const Outputs& gpu, const Outputs& cpu, std::size_t step = 1) {
    const std::size_t V = s.mesh.vertexCount;
    int failures = 0;
    for (std::size_t i = 0; i < s.instances && failures < 10; i += step) {
        for (std::size_t v = 0; v < V && failures < 10; ++v) {
            const OracleVertex o = oracleSkinVertex(s.mesh, v, s.pose, i);
            const std::size_t at = i * V + v;
            const auto check = [&](const char* what, double got, double bound) {
                if (got <= bound) return;
                ++failures;
                ADD_FAILURE() << what << " of instance " << i << " vertex " << v << " off by "
                              << got << " > " << bound;
            };
            check("position vs oracle", glm::length(Vec3<double>(gpu.positions[at]) - o.position),
                  o.positionTol);
            check("position vs CPU", glm::length(gpu.positions[at] - cpu.positions[at]),
                  2 * o.positionTol);
            if (!gpu.normals.empty()) {
                check("normal vs oracle", glm::length(Vec3<double>(gpu.normals[at]) - o.normal),
                      o.normalTol);
                check("normal vs CPU", glm::length(gpu.normals[at] - cpu.normals[at]),
                      2 * o.normalTol);
            }
            if (!gpu.tangents.empty()) {
                const glm::vec3 t(gpu.tangents[at]);
                check("tangent vs oracle", glm::length(Vec3<double>(t) - o.tangent), o.tangentTol);
                check("tangent vs CPU", glm::length(t - glm::vec3(cpu.tangents[at])),
                      2 * o.tangentTol);
                if (gpu.tangents[at].w != s.mesh.tangents[v].w) {
                    ++failures;
                    ADD_FAILURE() << "tangent w not kept at instance " << i << " vertex " << v;
                }
            }
        }
    }
}

// Reads `bytes` at `offset` of a device buffer through a copy into a readback buffer.
std::vector<std::byte> readBack(Context& ctx, VkBuffer buffer, VkDeviceSize offset,
                                VkDeviceSize bytes) {
    auto rb = Buffer::create(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::readback);
    EXPECT_TRUE(rb.ok());
    auto sub = vqm::gpu::Submission::create(ctx);
    EXPECT_TRUE(sub.ok());
    VkCommandBuffer cb = sub->begin().value();
    VkBufferCopy c{offset, 0, bytes};
    vkCmdCopyBuffer(cb, buffer, rb->handle(), 1, &c);
    vqm::gpu::memoryBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                            VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    EXPECT_TRUE(sub->submit().ok());
    EXPECT_TRUE(sub->wait().ok());
    EXPECT_TRUE(rb->invalidate(0, bytes).ok());
    std::vector<std::byte> out(bytes);
    std::memcpy(out.data(), rb->mapped(), bytes);
    return out;
}

template <typename V>
std::vector<V> asVectors(const std::vector<std::byte>& bytes) {
    std::vector<V> v(bytes.size() / sizeof(V));
    std::memcpy(static_cast<void*>(v.data()), bytes.data(), v.size() * sizeof(V));
    return v;
}

class gpu_skinning : public GpuTest, public ::testing::WithParamInterface<bool> {
  protected:
    Context& openCase(vqm::gpu::ContextOptions o) {
        o.forceStaging = GetParam();
        Context& ctx = open(o);
        EXPECT_EQ(ctx.directMemory(), !GetParam() && ctx.deviceInfo().unifiedMemory);
        return ctx;
    }
    Context& openCase() { return openCase(options()); }
};

TEST_P(gpu_skinning, MatchesCpuReferenceForEveryInfluenceCount) {
    Context& ctx = openCase();
    const std::size_t wg = ctx.workgroupSize();
    for (std::uint32_t K : {1u, 2u, 4u, 5u, 8u}) {
        for (std::size_t V : {std::size_t(1), wg - 1, wg + 1, std::size_t(1009)}) {
            SCOPED_TRACE("K = " + std::to_string(K) + ", V = " + std::to_string(V));
            const Scene s = randomScene(100 + K * 7 + V, V, K, 7, 3);
            const Outputs cpu = cpuReference(s);
            for (bool devicePalette : {true, false}) {
                SCOPED_TRACE(devicePalette ? "palette on the device" : "host palette");
                Outputs gpu(V * s.instances);
                const Status st = vqm::gpu::run(ctx, gpuJob(s, gpu, devicePalette));
                ASSERT_TRUE(st.ok()) << st.error().message;
                EXPECT_EQ(ctx.lastRunStats().submissions, 1u);
                EXPECT_EQ(ctx.lastRunStats().staged, GetParam() || !ctx.directMemory());
                expectMatches(s, gpu, cpu);
            }
        }
    }
}

// A large skeleton (1,000 joints: 96 KB of palette an instance) against the reference.
TEST_P(gpu_skinning, LargeSkeletonsMatchToo) {
    Context& ctx = openCase();
    const Scene s = randomScene(1000, 700, 8, 1000, 3);
    Outputs gpu(700 * 3);
    const Status st = vqm::gpu::run(ctx, gpuJob(s, gpu, true));
    ASSERT_TRUE(st.ok()) << st.error().message;
    expectMatches(s, gpu, cpuReference(s));
}

TEST_P(gpu_skinning, SkipsNormalsAndTangentsWhenNotAsked) {
    Context& ctx = openCase();
    const Scene s = randomScene(5, 300, 4, 6, 2);
    const Outputs cpu = cpuReference(s, false, false);
    Outputs gpu(300 * 2, false, false);
    const Status st = vqm::gpu::run(ctx, gpuJob(s, gpu, true));
    ASSERT_TRUE(st.ok()) << st.error().message;
    expectMatches(s, gpu, cpu);
}

TEST_P(gpu_skinning, BindPoseSkinsToRestPositions) {
    Context& ctx = openCase();
    Random rng(9);
    Scene s;
    s.joints = 19;
    s.instances = 3;
    s.mesh = randomSkinMesh(rng, 500, 8, s.joints);
    for (std::size_t j = 0; j < s.joints; ++j)
        s.pose.inverseBinds.push_back(Mat4<float>(oracleMatrix(rng.vqm(j % 2 == 0))));
    for (std::size_t i = 0; i < s.instances; ++i)
        for (std::size_t j = 0; j < s.joints; ++j)
            s.pose.globals.push_back(fromMatrix(affineInverse(s.pose.inverseBinds[j])).value());
    Outputs gpu(500 * 3);
    ASSERT_TRUE(vqm::gpu::run(ctx, gpuJob(s, gpu, true)).ok());
    for (std::size_t i = 0; i < 3; ++i) {
        for (std::size_t v = 0; v < 500; ++v) {
            // The derivation of the CPU reference's bind-pose test (test_skinning.cpp), in float
            // on the device: measured on lavapipe 5.1e-6 (positions) and 4.2e-7 (normals); the
            // bounds are about 4x those.
            EXPECT_LE(glm::length(gpu.positions[i * 500 + v] - s.mesh.positions[v]), 2e-5f);
            EXPECT_LE(glm::length(gpu.normals[i * 500 + v] - s.mesh.normals[v]), 2e-6f);
        }
    }
}

// Tiny limits: bindings of 4 KiB and dispatches of 2 workgroups cut the palette and the mesh into
// many chunks (vertex ranges, then one instance each), and the results are bit for bit those of
// the unchunked run (the same operations per vertex).
TEST_P(gpu_skinning, ChunksAtTinyLimitsGiveTheSameResults) {
    const Scene s = randomScene(77, 1000, 8, 5, 6);
    Outputs whole(1000 * 6);
    {
        Context& ctx = openCase();
        ASSERT_TRUE(vqm::gpu::run(ctx, gpuJob(s, whole, true)).ok());
        EXPECT_LE(ctx.lastRunStats().chunks, 2u);
    }
    closeAndCheck();
    for (int round = 0; round < 2; ++round) {
        SCOPED_TRACE(round == 0 ? "4 KiB bindings" : "2 workgroups a dispatch");
        auto o = options();
        o.maxBindingBytes = round == 0 ? 4096 : 0;
        o.maxGroupsPerDispatch = round == 0 ? 0 : 2;
        Context& ctx = openCase(o);
        Outputs chunked(1000 * 6);
        const Status st = vqm::gpu::run(ctx, gpuJob(s, chunked, true));
        ASSERT_TRUE(st.ok()) << st.error().message;
        EXPECT_GT(ctx.lastRunStats().chunks, 10u);
        EXPECT_EQ(ctx.lastRunStats().submissions, 1u);
        EXPECT_EQ(chunked.positions, whole.positions);
        EXPECT_EQ(chunked.normals, whole.normals);
        EXPECT_EQ(chunked.tangents, whole.tangents);
        closeAndCheck();
    }
    // A palette of one instance that cannot fit one binding is refused, not cut.
    auto o = options();
    o.maxBindingBytes = 256;
    Context& ctx = openCase(o);
    Outputs out(1000 * 6);
    const Status st = vqm::gpu::run(ctx, gpuJob(s, out, true));
    ASSERT_FALSE(st.ok());
    EXPECT_EQ(st.error().code, Errc::unsupported) << st.error().message;
}

// The renderer's path: the mesh uploaded once, two poses skinned into one buffer the caller owns
// at offsets that are multiples of 4 but not of the device's offset alignment, and read back.
TEST_P(gpu_skinning, SkinsIntoACallerOwnedBufferAtAnyOffset) {
    Context& ctx = openCase();
    const std::size_t V = 777, I = 4, J = 9;
    Scene s = randomScene(31, V, 4, J, I);
    auto mesh = vqm::gpu::SkinnedMesh::create(ctx, s.mesh.view(), s.pose.inverseBinds);
    ASSERT_TRUE(mesh.ok()) << mesh.error().message;
    const VkDeviceSize posOff = 4, nrmOff = 4 + I * V * 12 + 36, tanOff = nrmOff + I * V * 12 + 20;
    const VkDeviceSize total = tanOff + I * V * 16 + 8;
    auto buffer = Buffer::create(
        ctx, total, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
        MemoryUse::device);
    ASSERT_TRUE(buffer.ok()) << buffer.error().message;
    for (int pose = 0; pose < 2; ++pose) {
        SCOPED_TRACE("pose " + std::to_string(pose));
        if (pose == 1) {
            Random rng(32);
            s.pose.globals = randomSkinPose<float>(rng, J, I).globals;
            ASSERT_TRUE(
                makeSkinPalette<float>(s.pose.globals, s.pose.inverseBinds, I, s.palette).ok());
        }
        const vqm::gpu::SkinTargets targets{
            {buffer->handle(), posOff}, {buffer->handle(), nrmOff}, {buffer->handle(), tanOff}};
        const Status st = vqm::gpu::skinInto(ctx, *mesh, s.pose.globals, I, targets);
        ASSERT_TRUE(st.ok()) << st.error().message;
        Outputs gpu(0);
        gpu.positions = asVectors<glm::vec3>(readBack(ctx, buffer->handle(), posOff, I * V * 12));
        gpu.normals = asVectors<glm::vec3>(readBack(ctx, buffer->handle(), nrmOff, I * V * 12));
        gpu.tangents = asVectors<glm::vec4>(readBack(ctx, buffer->handle(), tanOff, I * V * 16));
        expectMatches(s, gpu, cpuReference(s));
    }
}

TEST_P(gpu_skinning, ReturnsBuffersThatHoldTheResult) {
    Context& ctx = openCase();
    const std::size_t V = 400, I = 3;
    const Scene s = randomScene(12, V, 8, 11, I);
    auto mesh = vqm::gpu::SkinnedMesh::create(ctx, s.mesh.view(), s.pose.inverseBinds);
    ASSERT_TRUE(mesh.ok()) << mesh.error().message;
    auto out = vqm::gpu::skin(ctx, *mesh, s.pose.globals, I, true, false);
    ASSERT_TRUE(out.ok()) << out.error().message;
    EXPECT_FALSE(out->tangents);
    EXPECT_EQ(out->positions.mapped() != nullptr, ctx.directMemory());
    Outputs gpu(0);
    gpu.positions = asVectors<glm::vec3>(readBack(ctx, out->positions.handle(), 0, I * V * 12));
    gpu.normals = asVectors<glm::vec3>(readBack(ctx, out->normals.handle(), 0, I * V * 12));
    expectMatches(s, gpu, cpuReference(s, true, false));
}

// 1,000 instances of a CesiumMan-sized mesh (3,273 vertices, 19 joints, 4 influences) in one
// submission; the oracle checks every 7th instance, the CPU reference every instance.
TEST_P(gpu_skinning, ThousandInstancesInOneSubmission) {
    Context& ctx = openCase();
    const std::size_t V = 3273, I = 1000, J = 19;
    const Scene s = randomScene(2024, V, 4, J, I);
    Outputs gpu(V * I);
    const Status st = vqm::gpu::run(ctx, gpuJob(s, gpu, true));
    ASSERT_TRUE(st.ok()) << st.error().message;
    EXPECT_EQ(ctx.lastRunStats().submissions, 1u);
    const Outputs cpu = cpuReference(s);
    expectMatches(s, gpu, cpu, 7);
    std::size_t far = 0;
    for (std::size_t e = 0; e < V * I; ++e)
        if (glm::length(gpu.positions[e] - cpu.positions[e]) >
            1e-4f * (1.0f + glm::length(cpu.positions[e])))
            ++far;
    EXPECT_EQ(far, 0u);
}

// Posing and skinning in one submission (poseAndSkinInto) against the two-step path: the
// hierarchy by gpu::run of a LocalToModelJob (the same shader and law), the joints gathered on the
// host, then the reference; the bounds are the reference's, with the two-step models as the pose
// (the one-submission models differ from them only by the renormalisation of q on unpacking, an
// ulp).
TEST_P(gpu_skinning, PosesAndSkinsInOneSubmission) {
    Random rng(606);
    const std::size_t nodes = 30, J = 19, I = 40, V = 900;
    const std::vector<std::int32_t> parents = randomForest(rng, int(nodes), 0.15);
    std::vector<std::uint32_t> jointNodes(nodes);
    std::iota(jointNodes.begin(), jointNodes.end(), 0u);
    std::shuffle(jointNodes.begin(), jointNodes.end(), rng.engine());
    jointNodes.resize(J);
    std::vector<VQM> locals;
    for (std::size_t e = 0; e < nodes * I; ++e)
        locals.push_back(
            VQMd(rng.vec(-1, 1), rng.unitQuat(), rng.diagonalScale(0.8, 1.25)).cast<float>());
    Scene s;
    s.mesh = randomSkinMesh(rng, V, 4, J);
    s.joints = J;
    s.instances = I;
    for (std::size_t j = 0; j < J; ++j)
        s.pose.inverseBinds.push_back(Mat4<float>(oracleMatrix(rng.vqm(j % 2 == 0))));
    for (int round = 0; round < 2; ++round) {
        SCOPED_TRACE(round == 0 ? "device limits" : "8 KiB bindings, 2 workgroups a dispatch");
        if (round == 1) closeAndCheck();  // round 0's objects are gone: check its messages
        auto o = options();
        if (round == 1) {
            o.maxBindingBytes = 8192;
            o.maxGroupsPerDispatch = 2;
        }
        Context& ctx = openCase(o);
        std::vector<VQM> models(nodes * I);
        const vqm::LocalToModelJob<float> hierarchy{parents, nullptr, I, locals, models};
        ASSERT_TRUE(vqm::gpu::run(ctx, hierarchy, {vqm::gpu::HierarchyStrategy::levels}).ok());
        s.pose.globals.clear();
        for (std::size_t i = 0; i < I; ++i)
            for (std::size_t j = 0; j < J; ++j)
                s.pose.globals.push_back(models[i * nodes + jointNodes[j]]);
        s.palette.assign(J * I, {});
        ASSERT_TRUE(makeSkinPalette<float>(s.pose.globals, s.pose.inverseBinds, I, s.palette).ok());

        auto mesh = vqm::gpu::SkinnedMesh::create(ctx, s.mesh.view(), s.pose.inverseBinds);
        ASSERT_TRUE(mesh.ok()) << mesh.error().message;
        auto skeleton = vqm::gpu::SkinSkeleton::create(ctx, parents, jointNodes);
        ASSERT_TRUE(skeleton.ok()) << skeleton.error().message;
        auto out = vqm::gpu::skin(ctx, *mesh, s.pose.globals, I);  // buffers of the right size
        ASSERT_TRUE(out.ok()) << out.error().message;
        const vqm::gpu::SkinTargets targets{
            {out->positions.handle(), 0}, {out->normals.handle(), 0}, {out->tangents.handle(), 0}};
        // Overwrite the two-step results so that only the one-submission path can match.
        Random other(1);
        const auto wrong = randomSkinPose<float>(other, J, I).globals;
        ASSERT_TRUE(vqm::gpu::skinInto(ctx, *mesh, wrong, I, targets).ok());
        const Status st = vqm::gpu::poseAndSkinInto(ctx, *mesh, *skeleton, locals, I, targets);
        ASSERT_TRUE(st.ok()) << st.error().message;
        EXPECT_EQ(ctx.lastRunStats().submissions, 1u);
        if (round == 1) {
            EXPECT_GT(ctx.lastRunStats().chunks, 10u);
        }
        Outputs gpu(0);
        gpu.positions = asVectors<glm::vec3>(readBack(ctx, out->positions.handle(), 0, I * V * 12));
        gpu.normals = asVectors<glm::vec3>(readBack(ctx, out->normals.handle(), 0, I * V * 12));
        gpu.tangents = asVectors<glm::vec4>(readBack(ctx, out->tangents.handle(), 0, I * V * 16));
        expectMatches(s, gpu, cpuReference(s));

        // Refusals.
        const auto code = [&](const Status& r) { return r.ok() ? Errc::device : r.error().code; };
        EXPECT_EQ(code(vqm::gpu::poseAndSkinInto(
                      ctx, *mesh, *skeleton, std::span(locals).first(nodes * I - 1), I, targets)),
                  Errc::size_mismatch);
        std::vector<VQM> bad = locals;
        bad[nodes + 3] = VQM(VQM::Unchecked{}, Vec3<float>(INFINITY, 0, 0), Quat<float>(1, 0, 0, 0),
                             Mat3<float>(1));
        const Status nf = vqm::gpu::poseAndSkinInto(ctx, *mesh, *skeleton, bad, I, targets);
        ASSERT_FALSE(nf.ok());
        EXPECT_EQ(nf.error().code, Errc::non_finite);
        EXPECT_NE(nf.error().message.find("node 3 of instance 1"), std::string::npos)
            << nf.error().message;
        auto fewer = vqm::gpu::SkinSkeleton::create(ctx, parents, std::span(jointNodes).first(5));
        ASSERT_TRUE(fewer.ok());
        EXPECT_EQ(code(vqm::gpu::poseAndSkinInto(ctx, *mesh, *fewer, locals, I, targets)),
                  Errc::size_mismatch);
        std::vector<std::uint32_t> outside = jointNodes;
        outside[4] = nodes;
        EXPECT_EQ(vqm::gpu::SkinSkeleton::create(ctx, parents, outside).error().code,
                  Errc::index_out_of_range);
        std::vector<std::int32_t> cycle = parents;
        cycle[0] = 0;
        EXPECT_EQ(vqm::gpu::SkinSkeleton::create(ctx, cycle, jointNodes).error().code,
                  Errc::hierarchy_cycle);
    }
}

TEST_P(gpu_skinning, RefusesBadInput) {
    Context& ctx = openCase();
    const Scene s = randomScene(3, 50, 4, 5, 2);
    Outputs out(100);
    const auto refused = [](const Status& st, Errc code, const char* says) {
        ASSERT_FALSE(st.ok());
        EXPECT_EQ(st.error().code, code) << st.error().message;
        EXPECT_NE(st.error().message.find(says), std::string::npos) << st.error().message;
    };
    // The device and the reference refuse a job alike: validation is the job's own.
    const auto refusedBoth = [&](const SkinningJob<float>& job, Errc code, const char* says) {
        refused(vqm::gpu::run(ctx, job), code, says);
        refused(job.run(), code, says);
    };
    {
        auto job = gpuJob(s, out, true);
        job.palette = s.palette;
        refusedBoth(job, Errc::invalid_argument, "either");
    }
    {
        auto job = gpuJob(s, out, true);
        job.jointGlobals = job.jointGlobals.first(9);
        refusedBoth(job, Errc::size_mismatch, "joint globals");
    }
    {
        auto job = gpuJob(s, out, true);
        job.inverseBindMatrices = job.inverseBindMatrices.first(4);
        refusedBoth(job, Errc::size_mismatch, "inverse bind");
    }
    {
        Scene bad = s;
        bad.pose.inverseBinds[3][0][3] = 1.0f;
        auto job = gpuJob(bad, out, true);
        refusedBoth(job, Errc::projective_matrix, "joint 3");
    }
    {
        Scene bad = s;
        bad.pose.globals[7] =
            VQM(VQM::Unchecked{}, Vec3<float>(0, NAN, 0), Quat<float>(1, 0, 0, 0), Mat3<float>(1));
        auto job = gpuJob(bad, out, true);
        refusedBoth(job, Errc::non_finite, "joint 2 of instance 1");
    }
    {
        Scene bad = s;
        bad.mesh.joints[4 * 17 + 1] = 5;
        auto job = gpuJob(bad, out, true);
        refusedBoth(job, Errc::index_out_of_range, "vertex 17");
        refused(vqm::gpu::SkinnedMesh::create(ctx, bad.mesh.view(), bad.pose.inverseBinds).error(),
                Errc::index_out_of_range, "vertex 17");
    }
    {
        auto job = gpuJob(s, out, false);
        job.positions = job.positions.first(99);
        refusedBoth(job, Errc::size_mismatch, "output positions");
    }
    {
        // Dual-quaternion skinning is the CPU reference's alone: the device says so, the
        // reference runs the same job.
        auto job = gpuJob(s, out, true);
        job.method = vqm::SkinningMethod::dualQuaternion;
        refused(vqm::gpu::run(ctx, job), Errc::unsupported, "dual-quaternion");
        for (const auto& p : out.positions) EXPECT_EQ(p, glm::vec3(-3));  // nothing written
        ASSERT_TRUE(job.run().ok());
        for (auto& p : out.positions) p = glm::vec3(-3);
        for (auto& n : out.normals) n = glm::vec3(-3);
        for (auto& t : out.tangents) t = glm::vec4(-3);
    }
    for (const auto& p : out.positions) EXPECT_EQ(p, glm::vec3(-3));  // nothing written

    TestSkinMesh plain = s.mesh;
    plain.normals.clear();
    plain.tangents.clear();
    auto mesh = vqm::gpu::SkinnedMesh::create(ctx, plain.view(), s.pose.inverseBinds);
    ASSERT_TRUE(mesh.ok()) << mesh.error().message;
    auto buffer = Buffer::create(ctx, 4096, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryUse::device);
    ASSERT_TRUE(buffer.ok());
    const VkBuffer b = buffer->handle();
    refused(vqm::gpu::skinInto(ctx, *mesh, s.pose.globals, 2, {}), Errc::invalid_argument,
            "position target");
    refused(vqm::gpu::skinInto(ctx, *mesh, s.pose.globals, 2, {{b, 2}, {}, {}}),
            Errc::invalid_argument, "multiple of 4");
    refused(vqm::gpu::skinInto(ctx, *mesh, s.pose.globals, 2, {{b, 0}, {b, 1200}, {}}),
            Errc::invalid_argument, "no normals");
    refused(vqm::gpu::skinInto(ctx, *mesh, s.pose.globals, 3, {{b, 0}, {}, {}}),
            Errc::size_mismatch, "joint globals");
    // 2 instances x 50 vertices x 12 bytes = 1200 bytes: not at offset 3000 of 4096.
    refused(vqm::gpu::skinInto(ctx, *mesh, s.pose.globals, 2, {{b, 3000}, {}, {}}),
            Errc::size_mismatch, "cannot hold 1200 bytes");
}

TEST_P(gpu_skinning, EmptyInputsSubmitNothing) {
    Context& ctx = openCase();
    const Scene s = randomScene(4, 0, 4, 3, 2);
    Outputs out(0);
    ASSERT_TRUE(vqm::gpu::run(ctx, gpuJob(s, out, true)).ok());
    EXPECT_EQ(ctx.lastRunStats().submissions, 0u);
    Scene none = randomScene(4, 10, 4, 3, 0);
    ASSERT_TRUE(vqm::gpu::run(ctx, gpuJob(none, out, true)).ok());
}

INSTANTIATE_TEST_SUITE_P(gpu, gpu_skinning, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& i) {
                             return std::string(i.param ? "staging" : "direct");
                         });

}  // namespace
}  // namespace vqm::test::gpu
