// Tests for hierarchy.hpp (analyzeHierarchy: parents in any order, levels, cycles, bad indices)
// and for why hierarchies need VQM: with non-uniform scale under rotation the TRS-with-vec3-scale
// rule is wrong while VQM composition is exact (MATH.md 3.12, test vector 4).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/hierarchy.hpp"
#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A random forest of n joints with parents in any order: built parents-first, then relabelled by
// a random permutation so that a parent may come after its child.

// Depth by walking up, independent of the library (inputs here are acyclic).
std::uint32_t walkDepth(const std::vector<std::int32_t>& parents, std::int32_t j) {
    std::uint32_t d = 0;
    while (parents[j] >= 0) {
        j = parents[j];
        ++d;
    }
    return d;
}

// Every documented invariant of HierarchyLevels.
void expectValidLevels(const std::vector<std::int32_t>& parents, const HierarchyLevels& lv) {
    const std::size_t n = parents.size();
    ASSERT_EQ(lv.jointCount(), n);
    ASSERT_EQ(lv.depth.size(), n);
    ASSERT_EQ(lv.order.size(), n);
    // order is a permutation.
    std::vector<std::uint32_t> position(n, std::numeric_limits<std::uint32_t>::max());
    for (std::size_t k = 0; k < n; ++k) {
        ASSERT_LT(lv.order[k], n);
        ASSERT_EQ(position[lv.order[k]], std::numeric_limits<std::uint32_t>::max())
            << "joint listed twice";
        position[lv.order[k]] = static_cast<std::uint32_t>(k);
    }
    std::uint32_t maxDepth = 0;
    for (std::size_t j = 0; j < n; ++j) {
        const std::int32_t p = parents[j];
        if (p < 0) {
            ASSERT_EQ(lv.depth[j], 0u) << "root " << j;
        } else {
            ASSERT_LT(position[p], position[j])
                << "parent " << p << " of joint " << j << " comes later";
            ASSERT_EQ(lv.depth[j], lv.depth[p] + 1) << "joint " << j;
        }
        ASSERT_EQ(lv.depth[j], walkDepth(parents, static_cast<std::int32_t>(j))) << "joint " << j;
        maxDepth = std::max(maxDepth, lv.depth[j]);
    }
    // levelStart: levelCount + 1 offsets from 0 to n; level d holds exactly the joints of depth d.
    const std::size_t levels = n == 0 ? 0 : maxDepth + 1;
    ASSERT_EQ(lv.levelCount(), levels);
    ASSERT_EQ(lv.levelStart.size(), levels + 1);
    ASSERT_EQ(lv.levelStart.front(), 0u);
    ASSERT_EQ(lv.levelStart.back(), n);
    for (std::size_t d = 0; d < levels; ++d) {
        ASSERT_LT(lv.levelStart[d], lv.levelStart[d + 1]) << "level " << d << " is empty";
        for (std::uint32_t k = lv.levelStart[d]; k < lv.levelStart[d + 1]; ++k)
            ASSERT_EQ(lv.depth[lv.order[k]], d) << "position " << k;
    }
}

// The joint named in an error message ("... joint 7 ..."), or -1.
long jointInMessage(const std::string& message) {
    static const std::regex re("joint (-?[0-9]+)");
    std::smatch m;
    return std::regex_search(message, m, re) ? std::stol(m[1]) : -1;
}

void expectError(const std::vector<std::int32_t>& parents, Errc code,
                 const std::set<long>& namedJoints) {
    const auto r = analyzeHierarchy(parents);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, code) << r.error().message;
    const long j = jointInMessage(r.error().message);
    EXPECT_TRUE(namedJoints.count(j)) << "message names joint " << j << ": " << r.error().message;
    EXPECT_THROW((void)r.value(), Exception);
}

// ---------------------------------------------------------------------------------------------
// analyzeHierarchy.

TEST(Hierarchy, Empty) {
    const std::vector<std::int32_t> none;
    const auto r = analyzeHierarchy(none);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->jointCount(), 0u);
    EXPECT_EQ(r->levelCount(), 0u);
    EXPECT_TRUE(r->order.empty());
    EXPECT_TRUE(r->depth.empty());
    expectValidLevels(none, *r);
    // A default HierarchyLevels is empty too.
    EXPECT_EQ(HierarchyLevels{}.levelCount(), 0u);
}

TEST(Hierarchy, SmallExamples) {
    const std::vector<std::int32_t> root{-1};
    const HierarchyLevels one = analyzeHierarchy(root).value();
    EXPECT_EQ(one.order, std::vector<std::uint32_t>({0}));
    EXPECT_EQ(one.levelStart, std::vector<std::uint32_t>({0, 1}));

    // Children before parents: 0 <- 1 <- 2 written backwards, plus a second root.
    const std::vector<std::int32_t> backwards{1, 3, -1, -1};
    const HierarchyLevels b = analyzeHierarchy(backwards).value();
    EXPECT_EQ(b.depth, std::vector<std::uint32_t>({2, 1, 0, 0}));
    EXPECT_EQ(b.levelCount(), 3u);
    EXPECT_EQ(b.levelStart, std::vector<std::uint32_t>({0, 2, 3, 4}));
    expectValidLevels(backwards, b);

    const std::vector<std::int32_t> roots(17, -1);
    const HierarchyLevels r = analyzeHierarchy(roots).value();
    EXPECT_EQ(r.levelCount(), 1u);
    expectValidLevels(roots, r);
}

TEST(Hierarchy, ShuffledForests) {
    Random rng(201);
    for (int i = 0; i < 400; ++i) {
        const int n = rng.integer(1, 200);
        const auto parents = randomForest(rng, n, i % 3 == 0 ? 0.0 : 0.1);
        const auto r = analyzeHierarchy(parents);
        ASSERT_TRUE(r.ok()) << r.error().message;
        expectValidLevels(parents, *r);
        if (HasFatalFailure()) FAIL() << "forest " << i;
    }
}

TEST(Hierarchy, LongChainInReverseOrder) {
    // 100,000 joints, each the parent of the one before: no recursion, linear time.
    const std::int32_t n = 100000;
    std::vector<std::int32_t> parents(n);
    for (std::int32_t j = 0; j < n; ++j) parents[j] = j + 1 < n ? j + 1 : -1;
    const HierarchyLevels lv = analyzeHierarchy(parents).value();
    ASSERT_EQ(lv.levelCount(), std::size_t(n));
    for (std::int32_t j = 0; j < n; ++j) ASSERT_EQ(lv.depth[j], std::uint32_t(n - 1 - j));
    for (std::int32_t k = 0; k < n; ++k) ASSERT_EQ(lv.order[k], std::uint32_t(n - 1 - k));
}

TEST(Hierarchy, SelfParentIsACycle) {
    expectError({0}, Errc::hierarchy_cycle, {0});
    expectError({-1, 0, 2, 1}, Errc::hierarchy_cycle, {2});
}

TEST(Hierarchy, TwoCycle) {
    expectError({1, 0}, Errc::hierarchy_cycle, {0, 1});
    expectError({-1, 0, 3, 2, 0}, Errc::hierarchy_cycle, {2, 3});
}

TEST(Hierarchy, LongerCycles) {
    // 2 -> 4 -> 3 -> 2, beside a valid tree.
    expectError({-1, 0, 4, 2, 3}, Errc::hierarchy_cycle, {2, 3, 4});
    // A tail leading into a cycle: 0 -> 1 -> 2 -> 3 -> 1. The tail joint 0 is not in the cycle.
    expectError({1, 2, 3, 1}, Errc::hierarchy_cycle, {1, 2, 3});
    // A cycle through every joint of a shuffled chain.
    Random rng(202);
    for (int i = 0; i < 50; ++i) {
        const int n = rng.integer(3, 60);
        std::vector<std::int32_t> perm(n);
        std::iota(perm.begin(), perm.end(), 0);
        std::shuffle(perm.begin(), perm.end(), rng.engine());
        std::vector<std::int32_t> parents(n);
        for (int k = 0; k < n; ++k) parents[perm[k]] = perm[(k + 1) % n];
        std::set<long> all;
        for (int k = 0; k < n; ++k) all.insert(k);
        expectError(parents, Errc::hierarchy_cycle, all);
    }
    // A valid forest with one root re-attached below one of its own descendants.
    for (int i = 0; i < 50; ++i) {
        auto parents = randomForest(rng, rng.integer(5, 100), 0.0);  // a single tree
        const auto root = std::find(parents.begin(), parents.end(), -1) - parents.begin();
        std::int32_t leaf = 0;
        while (leaf == root) ++leaf;
        parents[root] = leaf;
        // Every ancestor of the leaf, up to the old root, is on the cycle.
        std::set<long> cycle{static_cast<long>(root)};
        for (std::int32_t j = leaf; j != root; j = parents[j]) cycle.insert(j);
        expectError(parents, Errc::hierarchy_cycle, cycle);
    }
}

TEST(Hierarchy, OutOfRangeParents) {
    expectError({-1, 0, -2}, Errc::index_out_of_range, {2});
    expectError({-1, 3, 0}, Errc::index_out_of_range, {1});  // parent n
    expectError({-1, 0, 1, 99}, Errc::index_out_of_range, {3});
    expectError({std::numeric_limits<std::int32_t>::min()}, Errc::index_out_of_range, {0});
    expectError({-1, std::numeric_limits<std::int32_t>::max()}, Errc::index_out_of_range, {1});
    // The message also names the bad parent.
    const auto r = analyzeHierarchy(std::vector<std::int32_t>{-1, 0, -2});
    EXPECT_NE(r.error().message.find("-2"), std::string::npos) << r.error().message;
    // Out of range in a large shuffled forest.
    Random rng(203);
    auto parents = randomForest(rng, 150);
    parents[77] = 150;
    expectError(parents, Errc::index_out_of_range, {77});
    parents[77] = -2;
    expectError(parents, Errc::index_out_of_range, {77});
}

// ---------------------------------------------------------------------------------------------
// Non-uniform scale under rotation: TRS with a vec3 scale fails, VQM is exact (MATH.md 3.12).

// TRS with a per-axis scale, composed by the rule of Unreal FTransform::Multiply and RTM
// qvv_mul (MATH.md 3.12), with parent p and child c:
//     R = Rp Rc,    S = Sc * Sp (componentwise),    T = Rp (Sp * Tc) + Tp
struct TRS {
    Vec3<double> t{0.0};
    Quat<double> r{1.0, 0.0, 0.0, 0.0};
    Vec3<double> s{1.0};
};
TRS multiplyTRS(const TRS& p, const TRS& c) {
    return TRS{p.r * (p.s * c.t) + p.t, glm::normalize(p.r * c.r), c.s * p.s};
}
Vec3<double> applyTRS(const TRS& x, const Vec3<double>& p) {
    return x.r * (x.s * p) + x.t;
}
VQMd toVQM(const TRS& x) {
    return VQMd::fromTRS(x.t, x.r, x.s).value();
}

TEST(HierarchyScale, TestVector4TRSFailsVQMExact) {
    const TRS parent{Vec3<double>(0.0), Quat<double>(1, 0, 0, 0), Vec3<double>(2, 1, 1)};
    const TRS child{Vec3<double>(0.0), quatAxisAngle(Vec3<double>(0, 0, 1), kPi / 4).value(),
                    Vec3<double>(1.0)};
    const Vec3<double> p(1, 0, 0);
    const Vec3<double> want =
        applyMatrix(oracleMatrix(toVQM(parent)) * oracleMatrix(toVQM(child)), p);
    EXPECT_NEAR(want.x, 1.414214, 1e-6);
    EXPECT_NEAR(want.y, 0.707107, 1e-6);
    const Vec3<double> trs = applyTRS(multiplyTRS(parent, child), p);
    EXPECT_NEAR(trs.x, 1.414214, 1e-6);
    EXPECT_NEAR(trs.y, 1.414214, 1e-6);  // off by 0.707
    EXPECT_NEAR(trs.z, 0.0, 1e-12);
    const Vec3<double> vqm = compose(toVQM(parent), toVQM(child)) * p;
    EXPECT_LT(maxRelErr(vqm, want), 1e-14);
    // The world linear part is a shear: its columns are not orthogonal (col0 . col1 = -1.5).
    const glm::dmat3 L(oracleMatrix(toVQM(parent)) * oracleMatrix(toVQM(child)));
    EXPECT_NEAR(glm::dot(L[0], L[1]), -1.5, 1e-12);
}

// Random chains of 4 joints as in MATH.md 3.12: scales in [lo, hi], translations in [-1,1]^3,
// errors at the leaf cube corners [-1,1]^3 against the product of double matrices.
struct ChainErrors {
    double vqmMax = 0.0, vqmFloatMax = 0.0, trsMax = 0.0, trsMean = 0.0, maxColumnCos = 0.0;
};
ChainErrors randomChains(std::uint64_t seed, bool uniform, int chains) {
    Random rng(seed);
    ChainErrors e;
    double trsSum = 0.0;
    int samples = 0;
    for (int c = 0; c < chains; ++c) {
        glm::dmat4 matrix(1.0);
        VQMd vqm;
        VQM vqmFloat;
        TRS trs;
        for (int depth = 0; depth < 4; ++depth) {
            TRS local{rng.vec(-1, 1), rng.unitQuat(), rng.vec(0.5, 2)};
            if (uniform) local.s = Vec3<double>(local.s.x);
            matrix = matrix * oracleMatrix(toVQM(local));
            vqm = compose(vqm, toVQM(local));
            vqmFloat = compose(vqmFloat, toVQM(local).cast<float>());
            trs = multiplyTRS(trs, local);
        }
        const glm::dmat3 L(matrix);
        for (int a = 0; a < 3; ++a)
            for (int b = a + 1; b < 3; ++b)
                e.maxColumnCos = std::max(
                    e.maxColumnCos, std::abs(glm::dot(glm::normalize(L[a]), glm::normalize(L[b]))));
        for (int corner = 0; corner < 8; ++corner) {
            const Vec3<double> p(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
            const Vec3<double> want = applyMatrix(matrix, p);
            e.vqmMax = std::max(e.vqmMax, glm::length(vqm * p - want));
            e.vqmFloatMax = std::max(e.vqmFloatMax, maxRelErr(vqmFloat * Vec3<float>(p), want));
            const double trsErr = glm::length(applyTRS(trs, p) - want);
            e.trsMax = std::max(e.trsMax, trsErr);
            trsSum += trsErr;
            ++samples;
        }
    }
    e.trsMean = trsSum / samples;
    return e;
}

TEST(HierarchyScale, RandomChainsNonUniformScale) {
    const ChainErrors e = randomChains(204, false, 2000);
    EXPECT_LT(e.vqmMax, 1e-12);  // MATH.md: 2.8e-14
    EXPECT_LT(e.vqmFloatMax, kFloatTol);
    EXPECT_GT(e.trsMax, 5.0);   // MATH.md: 18.3
    EXPECT_GT(e.trsMean, 1.0);  // MATH.md: 4.4
    // Any TRS has orthogonal columns; these leaves do not.
    EXPECT_GT(e.maxColumnCos, 0.9);
}

TEST(HierarchyScale, TRSRuleIsExactForUniformScale) {
    // The control: the TRS rule above is right where it should be, so the failure above is the
    // rule's and not this test's.
    const ChainErrors e = randomChains(205, true, 2000);
    EXPECT_LT(e.trsMax, 1e-12);
    EXPECT_LT(e.vqmMax, 1e-12);
    EXPECT_LT(e.maxColumnCos, 1e-12);
}

}  // namespace
}  // namespace vqm::test
