// vqm::gpu::run of vqm::LocalToModelJob<float> against the reference (job.run()) and a double 4x4
// matrix chain: many instances of a random tree, a shuffled forest, a 100,000-deep chain (pointer
// jumping), both strategies forced on one input, the staging path, chunking across bindings,
// dispatches and submissions, empty and tiny jobs, and every invalid input. Validation is on and
// any message fails the test (GpuTest::TearDown); a missing device fails too.
//
// Tolerance. Model transforms are compared through their affine matrices [R(q) M | v] (a VQM is
// not unique, MATH.md 3.1), entry by entry, in double, relative to `scale` = |linear part|_F +
// the path translation size (sum over the path of |L_parent|_F |v_k|), computed in double.
// One float compose has a longest chain of about 18 roundings per entry (mat3_cast 3, then three
// 3x3 products of 3 multiplies and 2 adds each, with the quaternion product and normalisation
// feeding R(q)); with independent signs they add to about sqrt(18) = 4.2 eps of the factors'
// sizes, and kComposeUlps = 8 is twice that. Along a path of depth d the errors of the d composes
// add (first order), each relative to the running product, whatever the order of the products
// (levels multiply parent-first, pointer jumping in a balanced tree), so a model is within
// (d + 1) * 8 eps * scale of the exact one, and two float results (GPU and CPU) within twice
// that. The tree inputs keep scales within [0.7, 1.4] and shears within 0.1, so the running
// products stay of order one and the bound means something. Measured on lavapipe over the whole
// suite: at most 1.5 (d + 1) eps * scale against the double chain (5x below the tolerance), and a
// relative error of 1e-4 injected into the shader's parent translation fails every tree test.
//
// The 100,000-deep chain cannot use the depth-linear bound (1e5 * 8 eps = 0.1 of the result).
// Its rounding errors are independent and of either sign, so they add like a random walk: after
// d composes the error has a standard deviation of about sqrt(d) * 8 eps * scale, and the chain
// tolerance is kChainSigmas = 6 of those (about 1.8e-3 of the result at d = 1e5). The inputs
// make the product of 100,000 transforms stay bounded: rotations within 0.02 rad of the identity
// (any product of rotations is a rotation), scales within 1e-3 of one with random signs (the log
// of the product's scale is a random walk of step 5.8e-4: e^(+-0.18) at one sigma) and no shear,
// translations of at most 1e-2 per joint (about sqrt(1e5) * 1e-2 = 3 in all). Measured: about
// 1 sqrt(d) eps * scale at every depth (0.02 of the tolerance).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gpu/context.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/hierarchy.hpp"
#include "vqm/jobs.hpp"
#include "vqm/std430.hpp"
#include "vqm_gpu_test_support.hpp"
#include "vqm_test_support.hpp"

namespace {

using namespace vqm;
using vqm::gpu::Context;
using vqm::gpu::HierarchyStrategy;
using vqm::test::gpu::FastRandom;
using vqm::test::gpu::GpuTest;

inline constexpr double kComposeUlps = 8.0;
inline constexpr double kChainSigmas = 6.0;

// A transform none of the jobs may produce: outputs are filled with it to see what was written.
const VQM kSentinel(Vec3<float>(123.0f, -456.0f, 789.0f), quatWXYZ(0.0f, 1.0f, 0.0f, 0.0f),
                    Mat3<float>(7.0f));

// Parents before children (parents[j] < j): a random recursive tree, or a forest when roots > 1.
std::vector<std::int32_t> randomTree(std::size_t joints, FastRandom& rng, std::size_t roots = 1) {
    std::vector<std::int32_t> p(joints);
    for (std::size_t j = 0; j < joints; ++j)
        p[j] = j < roots ? -1 : static_cast<std::int32_t>(rng.next() % j);
    return p;
}

// The same hierarchy with its joints renumbered by a random permutation (parents may now come
// after their children).
std::vector<std::int32_t> shuffled(const std::vector<std::int32_t>& parents, FastRandom& rng) {
    const std::size_t n = parents.size();
    std::vector<std::int32_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    for (std::size_t i = n; i > 1; --i) std::swap(perm[i - 1], perm[rng.next() % i]);
    std::vector<std::int32_t> out(n);
    for (std::size_t j = 0; j < n; ++j) out[perm[j]] = parents[j] < 0 ? -1 : perm[parents[j]];
    return out;
}

// Local transforms: rotations anywhere, translations in [-t, t], M = diag(s) + shear with s in
// [sLo, sHi] and off-diagonal entries in [-shear, shear].
std::vector<VQM> randomLocals(std::size_t n, FastRandom& rng, float t = 1.0f, float sLo = 0.7f,
                              float sHi = 1.4f, float shear = 0.1f, float maxAngle = 3.14159f) {
    std::vector<VQM> out;
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3<float> axis;
        do axis = {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
        while (glm::length(axis) < 0.1f);
        axis = glm::normalize(axis);
        const float angle = rng.uniform(-maxAngle, maxAngle);
        const Quat<float> q = quatWXYZ(std::cos(angle / 2), axis.x * std::sin(angle / 2),
                                       axis.y * std::sin(angle / 2), axis.z * std::sin(angle / 2));
        Mat3<float> M(1.0f);
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r)
                M[c][r] = c == r ? rng.uniform(sLo, sHi) : rng.uniform(-shear, shear);
        out.emplace_back(Vec3<float>(rng.uniform(-t, t), rng.uniform(-t, t), rng.uniform(-t, t)), q,
                         M);
    }
    return out;
}

// The double-precision oracle for one hierarchy: model matrices of every instance by the 4x4
// chain model_j = model_parent * oracleMatrix(local_j), plus each joint's depth and the size of
// its affine entries along its path (see the tolerance note at the top).
struct Oracle {
    std::vector<glm::dmat4> models;
    std::vector<double> scale;         // per element: |linear part|_F + path translation length
    std::vector<std::uint32_t> depth;  // per joint
};

Oracle doubleOracle(const std::vector<std::int32_t>& parents, std::size_t instances,
                    const std::vector<VQM>& locals) {
    const HierarchyLevels lv = analyzeHierarchy(parents).value();
    const std::size_t n = parents.size();
    Oracle o;
    o.models.resize(locals.size());
    o.scale.resize(locals.size());
    o.depth = lv.depth;
    std::vector<double> lin(locals.size()), path(locals.size());
    for (std::size_t i = 0; i < instances; ++i) {
        for (std::uint32_t j : lv.order) {
            const std::size_t e = i * n + j;
            const VQMd l = locals[e].cast<double>();
            const glm::dmat4 local = vqm::test::oracleMatrix(l);
            const std::int32_t p = parents[j];
            const std::size_t pe = i * n + std::size_t(p < 0 ? 0 : p);
            o.models[e] = p < 0 ? local : o.models[pe] * local;
            double f = 0.0;
            for (int c = 0; c < 3; ++c)
                for (int r = 0; r < 3; ++r) f += o.models[e][c][r] * o.models[e][c][r];
            lin[e] = std::sqrt(f);
            // The translation is the sum over the path of L_parent v_k: bound by the sum of
            // |L_parent|_F |v_k|, the size every rounding of the translation is relative to.
            path[e] = p < 0 ? glm::length(l.v()) : path[pe] + lin[pe] * glm::length(l.v());
            o.scale[e] = lin[e] + path[e];
        }
    }
    return o;
}

glm::dmat4 affine(const VQM& t) {
    return vqm::test::oracleMatrix(t.cast<double>());
}

struct Worst {
    double ratio = 0.0;     // largest error / tolerance
    double relative = 0.0;  // largest error / scale
    std::size_t at = 0;
};

// Every model within tolerance(e) of `want`, entry by entry of the affine matrices.
template <typename Want, typename Tol>
Worst expectModelsClose(const std::vector<VQM>& got, Want want, Tol tolerance, const char* what) {
    Worst w;
    std::size_t bad = 0;
    for (std::size_t e = 0; e < got.size(); ++e) {
        const glm::dmat4 g = affine(got[e]);
        const glm::dmat4 r = want(e);
        const double err = vqm::test::maxAbsDiff(g, r);
        const double ratio = err / tolerance(e);
        if (!(ratio <= 1.0)) ++bad;
        if (!(ratio <= w.ratio)) {
            w.ratio = ratio;
            w.at = e;
        }
    }
    EXPECT_EQ(bad, 0u) << bad << " of " << got.size() << " models off " << what
                       << "; worst at element " << w.at << ", " << w.ratio << " x tolerance";
    return w;
}

double treeTolerance(const Oracle& o, std::size_t joints, std::size_t e) {
    const double d = double(o.depth[e % joints]) + 1.0;
    return 2.0 * kComposeUlps * double(FLT_EPSILON) * d * o.scale[e];
}

// GPU vs the float CPU twin and vs the double oracle, with the depth-linear tolerance.
void expectMatchesReferences(const std::vector<std::int32_t>& parents, std::size_t instances,
                             const std::vector<VQM>& locals, const std::vector<VQM>& gpu) {
    std::vector<VQM> cpu(locals.size(), kSentinel);
    ASSERT_TRUE((vqm::LocalToModelJob<float>{parents, nullptr, instances, locals, cpu}.run()));
    const Oracle o = doubleOracle(parents, instances, locals);
    const std::size_t n = parents.size();
    expectModelsClose(
        gpu, [&](std::size_t e) { return affine(cpu[e]); },
        [&](std::size_t e) { return treeTolerance(o, n, e); }, "the float CPU reference");
    // Against the exact (double) result only one side rounds in float: half the tolerance.
    expectModelsClose(
        gpu, [&](std::size_t e) { return o.models[e]; },
        [&](std::size_t e) { return treeTolerance(o, n, e) / 2.0; }, "the double matrix chain");
}

class gpu_hierarchy : public GpuTest {
  protected:
    // Runs the GPU job and returns its models (kSentinel where nothing was written).
    std::vector<VQM> runGpu(Context& ctx, const std::vector<std::int32_t>& parents,
                            std::size_t instances, const std::vector<VQM>& locals,
                            HierarchyStrategy strategy = HierarchyStrategy::automatic,
                            const HierarchyLevels* levels = nullptr) {
        std::vector<VQM> models(locals.size(), kSentinel);
        const vqm::LocalToModelJob<float> job{parents, levels, instances, locals, models};
        const Status s = vqm::gpu::run(ctx, job, {strategy});
        EXPECT_TRUE(s) << (s ? "" : s.error().message);
        return models;
    }
};

TEST_F(gpu_hierarchy, ThousandInstancesOfARandomTreeMatchCpuAndDouble) {
    Context& ctx = open();
    FastRandom rng(64);
    const std::size_t joints = 64, instances = 1000;
    const auto parents = randomTree(joints, rng);
    const auto locals = randomLocals(joints * instances, rng);
    const auto gpu = runGpu(ctx, parents, instances, locals);
    expectMatchesReferences(parents, instances, locals, gpu);

    const auto& st = ctx.lastRunStats();
    const auto lv = analyzeHierarchy(parents).value();
    EXPECT_EQ(vqm::gpu::chooseHierarchyStrategy(lv.levelCount(), joints, instances),
              HierarchyStrategy::levels);
    // One submission; one dispatch per level below the roots.
    EXPECT_EQ(st.submissions, 1u);
    EXPECT_EQ(st.dispatches, lv.levelCount() - 1);
    EXPECT_EQ(st.staged, !ctx.directMemory());
    if (ctx.timestampValidBits() != 0) {
        EXPECT_TRUE(st.timed);
        EXPECT_GT(st.kernelSeconds, 0.0);
    }
}

TEST_F(gpu_hierarchy, ShuffledForestMatchesCpu) {
    Context& ctx = open();
    FastRandom rng(7);
    const std::size_t joints = 300, instances = 37;
    const auto parents = shuffled(randomTree(joints, rng, 6), rng);
    // The shuffle put some parents after their children (the case the levels exist for).
    std::size_t later = 0;
    for (std::size_t j = 0; j < joints; ++j) later += parents[j] > std::int32_t(j);
    ASSERT_GT(later, 10u);
    const auto locals = randomLocals(joints * instances, rng);
    for (HierarchyStrategy s : {HierarchyStrategy::levels, HierarchyStrategy::pointerJumping}) {
        SCOPED_TRACE(vqm::gpu::hierarchyStrategyName(s));
        const auto gpu = runGpu(ctx, parents, instances, locals, s);
        expectMatchesReferences(parents, instances, locals, gpu);
    }
}

// A 100,000-deep chain, given leaf first (every parent after its child): pointer jumping in
// ceil(log2 1e5) = 17 rounds rather than 99,999 level dispatches.
TEST_F(gpu_hierarchy, HundredThousandDeepChainByPointerJumping) {
    Context& ctx = open();
    const std::size_t joints = 100'000, instances = 2;
    std::vector<std::int32_t> parents(joints);
    for (std::size_t j = 0; j < joints; ++j)
        parents[j] = j + 1 < joints ? static_cast<std::int32_t>(j + 1) : -1;
    FastRandom rng(100'000);
    const auto locals = randomLocals(joints * instances, rng, 0.01f, 0.999f, 1.001f, 0.0f, 0.02f);

    ASSERT_EQ(vqm::gpu::chooseHierarchyStrategy(joints, joints, instances),
              HierarchyStrategy::pointerJumping);
    ASSERT_EQ(vqm::gpu::pointerJumpingRounds(joints), 17u);
    const auto gpu = runGpu(ctx, parents, instances, locals);
    const auto& st = ctx.lastRunStats();
    EXPECT_EQ(st.submissions, 1u);
    EXPECT_EQ(st.dispatches, 17u * st.chunks);

    std::vector<VQM> cpu(locals.size(), kSentinel);
    ASSERT_TRUE((vqm::LocalToModelJob<float>{parents, nullptr, instances, locals, cpu}.run()));
    const Oracle o = doubleOracle(parents, instances, locals);
    const auto chainTolerance = [&](std::size_t e) {
        const double d = double(o.depth[e % joints]) + 1.0;
        return kChainSigmas * std::sqrt(d) * kComposeUlps * double(FLT_EPSILON) * o.scale[e];
    };
    // Every joint, the leaves (depth 99,999, element 0 of each instance) included.
    const Worst vsCpu = expectModelsClose(
        gpu, [&](std::size_t e) { return affine(cpu[e]); }, chainTolerance, "the CPU reference");
    const Worst vsDouble = expectModelsClose(
        gpu, [&](std::size_t e) { return o.models[e]; }, chainTolerance, "the double chain");
    for (std::size_t i = 0; i < instances; ++i) {
        const std::size_t leaf = i * joints;
        ASSERT_EQ(o.depth[0], joints - 1);
        const double err = vqm::test::maxAbsDiff(affine(gpu[leaf]), affine(cpu[leaf]));
        EXPECT_LE(err, chainTolerance(leaf)) << "leaf of instance " << i;
        RecordProperty("leaf_error_vs_cpu_" + std::to_string(i), std::to_string(err));
    }
    RecordProperty("worst_vs_cpu_tolerance_ratio", std::to_string(vsCpu.ratio));
    RecordProperty("worst_vs_double_tolerance_ratio", std::to_string(vsDouble.ratio));
    std::printf("chain: worst error / tolerance vs CPU %.3g, vs double %.3g; kernel %.3g s\n",
                vsCpu.ratio, vsDouble.ratio, st.kernelSeconds);
}

// The automatic choice: levels for shallow hierarchies or many instances, pointer jumping for
// deep ones, and always past 16,384 levels; no dispatch to save below 3 levels.
TEST(gpu_hierarchy_strategy, ChoiceFollowsTheCostModel) {
    using vqm::gpu::chooseHierarchyStrategy;
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(0), 0u);
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(1), 0u);
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(2), 1u);
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(3), 2u);
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(4), 2u);
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(5), 3u);
    EXPECT_EQ(vqm::gpu::pointerJumpingRounds(100'000), 17u);
    EXPECT_EQ(chooseHierarchyStrategy(1, 10, 1000), HierarchyStrategy::levels);
    EXPECT_EQ(chooseHierarchyStrategy(3, 3, 1), HierarchyStrategy::levels);
    EXPECT_EQ(chooseHierarchyStrategy(7, 64, 10'000), HierarchyStrategy::levels);
    EXPECT_EQ(chooseHierarchyStrategy(7, 64, 1), HierarchyStrategy::pointerJumping);
    EXPECT_EQ(chooseHierarchyStrategy(1000, 1000, 1), HierarchyStrategy::pointerJumping);
    EXPECT_EQ(chooseHierarchyStrategy(1000, 1000, 1000), HierarchyStrategy::levels);
    EXPECT_EQ(chooseHierarchyStrategy(100'000, 100'000, 1), HierarchyStrategy::pointerJumping);
    EXPECT_EQ(chooseHierarchyStrategy(100'000, 100'000, 1000), HierarchyStrategy::pointerJumping);
    EXPECT_EQ(chooseHierarchyStrategy(16'385, 16'385, 1000), HierarchyStrategy::levels);
    EXPECT_EQ(chooseHierarchyStrategy(16'386, 16'386, 1000), HierarchyStrategy::pointerJumping);
    EXPECT_STREQ(vqm::gpu::hierarchyStrategyName(HierarchyStrategy::pointerJumping),
                 "pointer-jumping");
}

TEST_F(gpu_hierarchy, BothStrategiesAgreeOnOneInput) {
    Context& ctx = open();
    FastRandom rng(2);
    // A caterpillar: a 120-deep spine with random side branches, so both strategies have work.
    const std::size_t spine = 120, joints = 400, instances = 53;
    std::vector<std::int32_t> parents(joints);
    for (std::size_t j = 0; j < joints; ++j)
        parents[j] = j == 0      ? -1
                     : j < spine ? static_cast<std::int32_t>(j - 1)
                                 : static_cast<std::int32_t>(rng.next() % j);
    parents = shuffled(parents, rng);
    const auto locals = randomLocals(joints * instances, rng, 1.0f, 0.95f, 1.05f, 0.03f);
    const auto lv = analyzeHierarchy(parents).value();
    const auto byLevels = runGpu(ctx, parents, instances, locals, HierarchyStrategy::levels, &lv);
    EXPECT_EQ(ctx.lastRunStats().dispatches, lv.levelCount() - 1);
    const auto byJumps =
        runGpu(ctx, parents, instances, locals, HierarchyStrategy::pointerJumping, &lv);
    EXPECT_EQ(ctx.lastRunStats().dispatches, vqm::gpu::pointerJumpingRounds(lv.levelCount()));
    expectMatchesReferences(parents, instances, locals, byLevels);
    expectMatchesReferences(parents, instances, locals, byJumps);
    const Oracle o = doubleOracle(parents, instances, locals);
    expectModelsClose(
        byJumps, [&](std::size_t e) { return affine(byLevels[e]); },
        [&](std::size_t e) { return treeTolerance(o, joints, e); }, "the levels strategy");
}

TEST_F(gpu_hierarchy, ForcedStagingPath) {
    auto o = options();
    o.forceStaging = true;
    Context& ctx = open(o);
    ASSERT_FALSE(ctx.directMemory());
    FastRandom rng(3);
    const std::size_t joints = 64, instances = 211;
    const auto parents = shuffled(randomTree(joints, rng, 2), rng);
    const auto locals = randomLocals(joints * instances, rng);
    for (HierarchyStrategy s : {HierarchyStrategy::levels, HierarchyStrategy::pointerJumping}) {
        SCOPED_TRACE(vqm::gpu::hierarchyStrategyName(s));
        const auto gpu = runGpu(ctx, parents, instances, locals, s);
        EXPECT_TRUE(ctx.lastRunStats().staged);
        expectMatchesReferences(parents, instances, locals, gpu);
    }
}

// More transforms than one storage binding holds (maxStorageBufferRange, 128 MiB on lavapipe),
// with the device's own limits: the instances are cut into chunks, all in one submission.
TEST_F(gpu_hierarchy, InstancesBeyondOneBinding) {
    Context& ctx = open();
    FastRandom rng(10);
    const std::size_t joints = 32;
    const auto parents = shuffled(randomTree(joints, rng), rng);
    const std::size_t fit = ctx.maxBindingBytes() / (joints * sizeof(vqm::gpu::VQMStd430));
    const std::size_t instances = fit + fit / 8 + 1;
    const auto locals = randomLocals(joints * instances, rng);
    const auto gpu = runGpu(ctx, parents, instances, locals);
    const auto& st = ctx.lastRunStats();
    EXPECT_EQ(st.chunks, 2u);
    EXPECT_EQ(st.submissions, 1u);
    std::vector<VQM> cpu(locals.size(), kSentinel);
    ASSERT_TRUE((vqm::LocalToModelJob<float>{parents, nullptr, instances, locals, cpu}.run()));
    // Instance by instance (the double oracle of all of them would take 300 MB).
    std::size_t bad = 0, worstAt = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < instances; ++i) {
        const std::vector<VQM> one(locals.begin() + i * joints, locals.begin() + (i + 1) * joints);
        const Oracle o = doubleOracle(parents, 1, one);
        for (std::size_t j = 0; j < joints; ++j) {
            const std::size_t e = i * joints + j;
            const double tol = treeTolerance(o, joints, j);
            const double r =
                std::max(vqm::test::maxAbsDiff(affine(gpu[e]), affine(cpu[e])) / tol,
                         2.0 * vqm::test::maxAbsDiff(affine(gpu[e]), o.models[j]) / tol);
            if (!(r <= 1.0)) ++bad;
            if (!(r <= worst)) {
                worst = r;
                worstAt = e;
            }
        }
    }
    EXPECT_EQ(bad, 0u) << "worst at element " << worstAt << ", " << worst << " x tolerance";
}

// Tiny device limits: a binding holds 3 instances, a dispatch 2 workgroups, a submission a few
// chunks; on both memory paths and with both strategies the results are those of one piece.
TEST_F(gpu_hierarchy, ChunksAcrossBindingsDispatchesAndSubmissions) {
    FastRandom rng(4);
    const std::size_t joints = 150, instances = 41;
    const auto parents = shuffled(randomTree(joints, rng, 3), rng);
    const auto locals = randomLocals(joints * instances, rng);
    for (bool staging : {false, true}) {
        auto o = options();
        o.forceStaging = staging;
        o.maxBindingBytes = 3 * joints * sizeof(vqm::gpu::VQMStd430) + 40;
        o.maxGroupsPerDispatch = 2;
        o.workgroupSize = 64;
        o.chunkBytes = 2 * joints * sizeof(vqm::gpu::VQMStd430);  // 16 instances a submission
        Context& ctx = open(o);
        for (HierarchyStrategy s : {HierarchyStrategy::levels, HierarchyStrategy::pointerJumping}) {
            SCOPED_TRACE(std::string(staging ? "staging, " : "direct, ") +
                         vqm::gpu::hierarchyStrategyName(s));
            const auto gpu = runGpu(ctx, parents, instances, locals, s);
            const auto& st = ctx.lastRunStats();
            EXPECT_GT(st.chunks, 3u);
            EXPECT_GT(st.submissions, 1u);
            expectMatchesReferences(parents, instances, locals, gpu);
        }
        closeAndCheck();
    }
}

// Instance counts around the workgroup size and a prime, on a one-joint and a two-level
// hierarchy; zero instances and zero joints.
TEST_F(gpu_hierarchy, TailSizesAndEmptyJobs) {
    Context& ctx = open();
    const std::uint32_t wg = ctx.workgroupSize();
    FastRandom rng(5);
    const std::vector<std::vector<std::int32_t>> hierarchies = {{-1}, {-1, 0}, {1, -1, 1}};
    for (const auto& parents : hierarchies) {
        for (std::size_t instances : {std::size_t(1), std::size_t(wg - 1), std::size_t(wg),
                                      std::size_t(wg + 1), std::size_t(1009)}) {
            SCOPED_TRACE(std::to_string(parents.size()) + " joints, " + std::to_string(instances) +
                         " instances");
            const auto locals = randomLocals(parents.size() * instances, rng);
            const auto gpu = runGpu(ctx, parents, instances, locals);
            expectMatchesReferences(parents, instances, locals, gpu);
        }
    }
    // Zero instances of a hierarchy: nothing to do, but the parent array is still checked.
    const std::vector<std::int32_t> tree = {-1, 0, 0};
    std::vector<VQM> none;
    EXPECT_TRUE(vqm::gpu::run(ctx, vqm::LocalToModelJob<float>{tree, nullptr, 0, none, none}));
    EXPECT_EQ(ctx.lastRunStats().dispatches, 0u);
    const std::vector<std::int32_t> cycle = {1, 0};
    const Status c = vqm::gpu::run(ctx, vqm::LocalToModelJob<float>{cycle, nullptr, 0, none, none});
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().code, Errc::hierarchy_cycle);
    // Zero joints: any instance count.
    EXPECT_TRUE(vqm::gpu::run(ctx, vqm::LocalToModelJob<float>{{}, nullptr, 5, none, none}));
    EXPECT_EQ(ctx.lastRunStats().dispatches, 0u);
}

// A NaN in one local transform poisons that joint's subtree on both sides, and nothing else.
TEST_F(gpu_hierarchy, NonFinitePassesThroughLikeOnTheCpu) {
    Context& ctx = open();
    FastRandom rng(11);
    const std::vector<std::int32_t> parents = {-1, 0, 1, 1, 0, 4};
    const std::size_t instances = 3;
    auto locals = randomLocals(parents.size() * instances, rng);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::size_t poisoned = 1 * parents.size() + 1;  // instance 1, joint 1: joints 1, 2, 3
    locals[poisoned] = VQM(VQM::Unchecked{}, Vec3<float>(nan, 0.0f, 0.0f), locals[poisoned].q(),
                           locals[poisoned].M());
    for (HierarchyStrategy s : {HierarchyStrategy::levels, HierarchyStrategy::pointerJumping}) {
        SCOPED_TRACE(vqm::gpu::hierarchyStrategyName(s));
        const auto gpu = runGpu(ctx, parents, instances, locals, s);
        std::vector<VQM> cpu(locals.size(), kSentinel);
        ASSERT_TRUE((vqm::LocalToModelJob<float>{parents, nullptr, instances, locals, cpu}.run()));
        for (std::size_t e = 0; e < gpu.size(); ++e) {
            const bool inSubtree = e >= poisoned && e < poisoned + 3;
            EXPECT_EQ(std::isnan(gpu[e].v().x), inSubtree) << "element " << e;
            EXPECT_EQ(std::isnan(cpu[e].v().x), inSubtree) << "element " << e;
            if (!inSubtree) {
                EXPECT_LE(vqm::test::maxAbsDiff(affine(gpu[e]), affine(cpu[e])), 1e-5)
                    << "element " << e;
            }
        }
    }
}

TEST_F(gpu_hierarchy, InvalidJobsAreRefusedLikeOnTheCpu) {
    Context& ctx = open();
    FastRandom rng(6);
    const std::vector<std::int32_t> parents = {-1, 0, 1, 1};
    const std::size_t instances = 3;
    const auto locals = randomLocals(parents.size() * instances, rng);
    const auto lvOther = analyzeHierarchy(std::vector<std::int32_t>{-1, 0, 0, 0}).value();
    const auto lvShort = analyzeHierarchy(std::vector<std::int32_t>{-1, 0}).value();
    const std::vector<std::int32_t> outOfRange = {-1, 0, 4, 1};
    const std::vector<std::int32_t> selfParent = {-1, 1, 1, 1};

    struct Case {
        const char* what;
        Errc code;
        std::span<const std::int32_t> parents;
        const HierarchyLevels* levels;
        std::size_t instances;
        std::size_t localCount, modelCount;
        HierarchyStrategy strategy = HierarchyStrategy::automatic;
    };
    const std::size_t n = locals.size();
    const Case cases[] = {
        {"locals too short", Errc::size_mismatch, parents, nullptr, instances, n - 1, n - 1},
        {"models too short", Errc::size_mismatch, parents, nullptr, instances, n, n - 1},
        {"models too long", Errc::size_mismatch, parents, nullptr, instances, n, n + 1},
        {"more instances than locals", Errc::size_mismatch, parents, nullptr, instances + 1, n, n},
        {"levels of fewer joints", Errc::size_mismatch, parents, &lvShort, instances, n, n},
        {"levels of another hierarchy", Errc::invalid_argument, parents, &lvOther, instances, n, n},
        {"parent out of range", Errc::index_out_of_range, outOfRange, nullptr, instances, n, n},
        {"self parent", Errc::hierarchy_cycle, selfParent, nullptr, instances, n, n},
        {"unknown strategy", Errc::unsupported, parents, nullptr, instances, n, n,
         static_cast<HierarchyStrategy>(7)},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.what);
        std::vector<VQM> models(c.modelCount, kSentinel);
        const vqm::LocalToModelJob<float> job{c.parents, c.levels, c.instances,
                                              std::span<const VQM>(locals.data(), c.localCount),
                                              models};
        const Status gpu = vqm::gpu::run(ctx, job, {c.strategy});
        ASSERT_FALSE(gpu);
        if (c.strategy == HierarchyStrategy::automatic) {
            // The CPU twin refuses it with the same code.
            const Status cpu = job.run();
            ASSERT_FALSE(cpu);
            EXPECT_EQ(gpu.error().code, cpu.error().code) << gpu.error().message;
        }
        EXPECT_EQ(gpu.error().code, c.code) << gpu.error().message;
        EXPECT_FALSE(gpu.error().message.empty());
        for (const VQM& m : models) EXPECT_EQ(affine(m), affine(kSentinel)) << "written on failure";
    }

    // locals and models overlapping in one array.
    std::vector<VQM> both(locals.begin(), locals.end());
    both.resize(n + 2, kSentinel);
    const vqm::LocalToModelJob<float> overlap{parents, nullptr, instances,
                                              std::span<const VQM>(both.data(), n),
                                              std::span<VQM>(both.data() + 2, n)};
    const Status s = vqm::gpu::run(ctx, overlap);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, Errc::invalid_argument);
    EXPECT_EQ(affine(both[n + 1]), affine(kSentinel));
}

TEST_F(gpu_hierarchy, CycleIsAClearErrorAndNothingIsWritten) {
    Context& ctx = open();
    FastRandom rng(8);
    // 0 is a root; 1 -> 2 -> 3 -> 1 is a cycle hanging off nothing.
    const std::vector<std::int32_t> parents = {-1, 3, 1, 2, 0};
    const auto locals = randomLocals(parents.size() * 4, rng);
    std::vector<VQM> models(locals.size(), kSentinel);
    const std::size_t before = ctx.lastRunStats().submissions;
    const vqm::LocalToModelJob<float> job{parents, nullptr, 4, locals, models};
    const Status s = vqm::gpu::run(ctx, job);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, Errc::hierarchy_cycle);
    EXPECT_NE(s.error().message.find("cycle"), std::string::npos) << s.error().message;
    EXPECT_EQ(ctx.lastRunStats().submissions, before);
    for (const VQM& m : models) EXPECT_EQ(affine(m), affine(kSentinel));
    for (HierarchyStrategy st : {HierarchyStrategy::levels, HierarchyStrategy::pointerJumping}) {
        const Status f = vqm::gpu::run(ctx, job, {st});
        ASSERT_FALSE(f);
        EXPECT_EQ(f.error().code, Errc::hierarchy_cycle);
    }
    for (const VQM& m : models) EXPECT_EQ(affine(m), affine(kSentinel));
}

// One context, jobs of growing and shrinking sizes and both strategies: buffers are reused and
// regrown without stale data leaking between runs.
TEST_F(gpu_hierarchy, OneContextManyJobs) {
    Context& ctx = open();
    FastRandom rng(9);
    for (std::size_t joints : {10u, 700u, 33u, 1u, 260u}) {
        for (std::size_t instances : {3u, 90u, 1u}) {
            const auto parents = shuffled(randomTree(joints, rng, 1 + joints / 50), rng);
            const auto locals = randomLocals(joints * instances, rng);
            for (HierarchyStrategy s :
                 {HierarchyStrategy::pointerJumping, HierarchyStrategy::levels}) {
                SCOPED_TRACE(std::to_string(joints) + " joints, " + std::to_string(instances) +
                             " instances, " + vqm::gpu::hierarchyStrategyName(s));
                const auto gpu = runGpu(ctx, parents, instances, locals, s);
                expectMatchesReferences(parents, instances, locals, gpu);
            }
        }
    }
}

}  // namespace
