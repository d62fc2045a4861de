// Tests for skinning.hpp, the CPU reference for linear blend skinning: makeSkinPalette and
// SkinningJob against independent double 4x4 matrices from the glTF formulas (random palettes
// with non-uniform and negative scale, 1..8 influences, many instances), normals perpendicular to
// skinned tangents under non-uniform scale, the bind pose skinning to the rest mesh, singular
// joints, and every refusal of validate() (outputs untouched).
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/skinning.hpp"
#include "vqm/vqm.hpp"
#include "vqm_skinning_test_support.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

VQM_SCALAR_TEST_SUITE(Skinning);

template <typename T>
std::vector<SkinPaletteStd430> paletteOf(const TestSkinPose<T>& pose, std::size_t instances) {
    std::vector<SkinPaletteStd430> pal(pose.globals.size());
    const Status s = makeSkinPalette<T>(pose.globals, pose.inverseBinds, instances, pal);
    EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
    return pal;
}

// A random mesh of V vertices with 4 influences over J joints, a pose of I instances and its
// palette, drawn in that order from one generator seeded with `seed`.
template <typename T>
struct SkinScene {
    TestSkinMesh mesh;
    TestSkinPose<T> pose;
    std::vector<SkinPaletteStd430> palette;
};

template <typename T>
SkinScene<T> randomSkinScene(std::uint64_t seed, std::size_t J, std::size_t V, std::size_t I) {
    Random rng(seed);
    SkinScene<T> s;
    s.mesh = randomSkinMesh(rng, V, 4, J);
    s.pose = randomSkinPose<T>(rng, J, I);
    s.palette = paletteOf(s.pose, I);
    return s;
}

struct SkinOutputs {
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::vec4> tangents;
    explicit SkinOutputs(std::size_t n)
        : positions(n, glm::vec3(-7)), normals(n, glm::vec3(-7)), tangents(n, glm::vec4(-7)) {}
};

template <typename T>
SkinningJob<T> jobFor(const TestSkinMesh& mesh, std::size_t joints, std::size_t instances,
                      const std::vector<SkinPaletteStd430>& pal, SkinOutputs& out) {
    SkinningJob<T> job;
    job.mesh = mesh.view();
    job.jointCount = joints;
    job.instances = instances;
    job.palette = pal;
    job.positions = out.positions;
    job.normals = out.normals;
    job.tangents = out.tangents;
    return job;
}

TYPED_TEST(Skinning, PaletteIsGlobalTimesInverseBind) {
    using T = TypeParam;
    Random rng(11);
    const std::size_t J = 9, I = 3;
    const auto pose = randomSkinPose<T>(rng, J, I);
    const auto pal = paletteOf(pose, I);
    // Relative to max(1, |entry|). An entry of A = (R M) B is 3 products of entries of R M (each
    // 3 products itself) with B's plus a translation: about 8 roundings, ~8 eps in float; N =
    // A^-T adds the adjugate over the determinant. The palette is stored as float, so for
    // T = double only its final rounding (2^-24 = 6e-8) is left. Measured: float affine 1.08e-6,
    // normal 1.13e-6 (9.5 eps); double 5.7e-8 and 5.4e-8. The bounds are about 3.5x those.
    const double tol = std::is_same_v<T, float> ? 4e-6 : 2e-7;
    for (std::size_t i = 0; i < I; ++i) {
        for (std::size_t j = 0; j < J; ++j) {
            const glm::dmat4 A = oracleJointMatrix(pose.globals[i * J + j], pose.inverseBinds[j]);
            const glm::dmat3 N = glm::transpose(glm::inverse(glm::dmat3(A)));
            const SkinPaletteStd430& e = pal[i * J + j];
            for (int r = 0; r < 3; ++r) {
                for (int c = 0; c < 4; ++c)
                    EXPECT_NEAR(e.affine[r][c], A[c][r], tol * std::max(1.0, std::abs(A[c][r])))
                        << "affine row " << r << " col " << c;
                for (int c = 0; c < 3; ++c)
                    EXPECT_NEAR(e.normal[r][c], N[c][r], tol * std::max(1.0, std::abs(N[c][r])))
                        << "normal row " << r << " col " << c;
                EXPECT_EQ(e.normal[r][3], 0.0f);
            }
        }
    }
}

TYPED_TEST(Skinning, MatchesDoubleMatrixOracle) {
    using T = TypeParam;
    Random rng(23);
    const std::size_t J = 7, V = 97;
    for (std::uint32_t K = 1; K <= kMaxSkinInfluences; ++K) {
        const std::size_t I = 1 + K % 4;
        const auto mesh = randomSkinMesh(rng, V, K, J);
        const auto pose = randomSkinPose<T>(rng, J, I);
        const auto pal = paletteOf(pose, I);
        SkinOutputs out(I * V);
        const Status s = jobFor<T>(mesh, J, I, pal, out).run();
        ASSERT_TRUE(s.ok()) << s.error().message;
        for (std::size_t i = 0; i < I; ++i) {
            for (std::size_t v = 0; v < V; ++v) {
                const OracleVertex o = oracleSkinVertex(mesh, v, pose, i);
                const std::size_t at = i * V + v;
                const double eP = glm::length(Vec3<double>(out.positions[at]) - o.position);
                const double eN = glm::length(Vec3<double>(out.normals[at]) - o.normal);
                const double eT =
                    glm::length(Vec3<double>(glm::vec3(out.tangents[at])) - o.tangent);
                EXPECT_LE(eP, o.positionTol) << "K " << K << " instance " << i << " vertex " << v;
                EXPECT_LE(eN, o.normalTol) << "K " << K << " instance " << i << " vertex " << v;
                EXPECT_LE(eT, o.tangentTol) << "K " << K << " instance " << i << " vertex " << v;
                EXPECT_EQ(out.tangents[at].w, mesh.tangents[v].w);
            }
        }
    }
}

// The second way to give the palette: joint globals and inverse binds, made into the palette by
// run() as makeSkinPalette makes it, so the outputs are those of the palette job, bit for bit.
TYPED_TEST(Skinning, PaletteFromGlobalsEqualsAGivenPalette) {
    using T = TypeParam;
    const std::size_t J = 6, V = 41, I = 3;
    const SkinScene<T> scene = randomSkinScene<T>(29, J, V, I);
    const auto& [mesh, pose, pal] = scene;
    SkinOutputs given(I * V), made(I * V);
    ASSERT_TRUE(jobFor<T>(mesh, J, I, pal, given).run().ok());
    const std::vector<SkinPaletteStd430> none;
    SkinningJob<T> job = jobFor<T>(mesh, J, I, none, made);
    job.jointGlobals = pose.globals;
    job.inverseBindMatrices = pose.inverseBinds;
    EXPECT_TRUE(job.paletteFromGlobals());
    const Status s = job.run();
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_EQ(0, std::memcmp(given.positions.data(), made.positions.data(),
                             given.positions.size() * sizeof(glm::vec3)));
    EXPECT_EQ(0, std::memcmp(given.normals.data(), made.normals.data(),
                             given.normals.size() * sizeof(glm::vec3)));
    EXPECT_EQ(0, std::memcmp(given.tangents.data(), made.tangents.data(),
                             given.tangents.size() * sizeof(glm::vec4)));
    // Both ways at once is refused, and so are globals of the wrong count.
    job.palette = pal;
    EXPECT_EQ(job.validate().error().code, Errc::invalid_argument);
    job.palette = {};
    job.jointGlobals = job.jointGlobals.first(J * I - 1);
    EXPECT_EQ(job.validate().error().code, Errc::size_mismatch);
}

TYPED_TEST(Skinning, WeightsAreDividedByTheirSum) {
    using T = TypeParam;
    Random rng(5);
    const std::size_t J = 4, V = 31;
    auto mesh = randomSkinMesh(rng, V, 4, J);
    const auto pose = randomSkinPose<T>(rng, J, 1);
    const auto pal = paletteOf(pose, 1);
    SkinOutputs a(V), b(V);
    ASSERT_TRUE(jobFor<T>(mesh, J, 1, pal, a).run().ok());
    for (float& w : mesh.weights) w *= 8.0f;  // a power of two: the quotients are exact
    ASSERT_TRUE(jobFor<T>(mesh, J, 1, pal, b).run().ok());
    for (std::size_t v = 0; v < V; ++v) {
        EXPECT_EQ(a.positions[v], b.positions[v]) << v;
        EXPECT_EQ(a.normals[v], b.normals[v]) << v;
    }
}

// Under non-uniform scale the inverse transpose keeps normals perpendicular to the surface: a
// vertex whose influences all name joints with one matrix is transformed rigidly by it, so the
// skinned normal is perpendicular to the skinned tangent. The affine 3x3 applied to normals (the
// common mistake) is not, which shows the check can fail.
TYPED_TEST(Skinning, NormalsStayPerpendicularToTangentsUnderNonUniformScale) {
    using T = TypeParam;
    Random rng(41);
    const std::size_t J = 6, V = 200, I = 4;
    auto mesh = randomSkinMesh(rng, V, 4, J);
    // Joints 2k and 2k+1 share a matrix; each vertex uses one such pair.
    for (std::size_t v = 0; v < V; ++v)
        for (std::uint32_t k = 0; k < 4; ++k)
            mesh.joints[v * 4 + k] = std::uint32_t(2 * (v % (J / 2)) + (k % 2));
    TestSkinPose<T> pose;
    for (std::size_t j = 0; j < J; ++j)
        pose.inverseBinds.push_back(Mat4<T>(oracleMatrix(rng.vqm(false))));
    for (std::size_t i = 0; i < I; ++i) {
        for (std::size_t j = 0; j < J; j += 2) {
            // Strongly non-uniform, one axis negative: scale (0.2, 3, -1.5) under a rotation.
            const Mat3<double> S = diagonal(Vec3<double>(0.2, 3.0, -1.5));
            const VQMd g(rng.vec(-3, 3), rng.unitQuat(), S);
            pose.globals.push_back(g.template cast<T>());
            // Joint j+1's global is chosen so that its joint matrix equals joint j's.
            const glm::dmat4 Aj = oracleJointMatrix(pose.globals.back(), pose.inverseBinds[j]);
            const glm::dmat4 Gj1 = Aj * affineInverse(glm::dmat4(pose.inverseBinds[j + 1]));
            pose.globals.push_back(fromMatrix(Mat4<T>(Gj1)).value());
        }
    }
    const auto pal = paletteOf(pose, I);
    SkinOutputs out(I * V);
    ASSERT_TRUE(jobFor<T>(mesh, J, I, pal, out).run().ok());
    double naiveWorst = 0;
    for (std::size_t i = 0; i < I; ++i) {
        for (std::size_t v = 0; v < V; ++v) {
            const glm::vec3 n = out.normals[i * V + v];
            const glm::vec3 t = glm::vec3(out.tangents[i * V + v]);
            EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
            EXPECT_NEAR(glm::length(t), 1.0f, 1e-5f);
            EXPECT_LE(std::abs(glm::dot(n, t)), 2e-4f) << "instance " << i << " vertex " << v;
            const glm::dmat3 A3(oracleJointMatrix(pose.globals[i * J + mesh.joints[v * 4]],
                                                  pose.inverseBinds[mesh.joints[v * 4]]));
            const Vec3<double> naive = glm::normalize(A3 * Vec3<double>(mesh.normals[v]));
            naiveWorst = std::max(naiveWorst, std::abs(glm::dot(naive, Vec3<double>(t))));
        }
    }
    EXPECT_GT(naiveWorst, 0.1) << "the pose does not distinguish inverse transpose from affine";
}

// Bind pose: global(j) = inverse(inverseBind(j)) makes every joint matrix the identity, so the
// mesh skins to its rest positions, normals and tangents, for any weights.
TYPED_TEST(Skinning, BindPoseSkinsToRestPositions) {
    using T = TypeParam;
    Random rng(3);
    const std::size_t J = 19, V = 300, I = 2;
    const auto mesh = randomSkinMesh(rng, V, 8, J);
    TestSkinPose<T> pose;
    for (std::size_t j = 0; j < J; ++j)
        pose.inverseBinds.push_back(Mat4<T>(oracleMatrix(rng.vqm(j % 2 == 0))));
    for (std::size_t i = 0; i < I; ++i)
        for (std::size_t j = 0; j < J; ++j)
            pose.globals.push_back(fromMatrix(affineInverse(pose.inverseBinds[j])).value());
    const auto pal = paletteOf(pose, I);
    SkinOutputs out(I * V);
    ASSERT_TRUE(jobFor<T>(mesh, J, I, pal, out).run().ok());
    // Each entry of the joint matrix G B - I is a few roundings of products of entries up to ~10
    // (from the random inverse binds), some 10 eps, which moves positions |x| <= 2 by a few 1e-6
    // in float; the renormalised normals and tangents move by a few eps. T = double leaves the
    // rounding of the float outputs (2^-24 |x| a component, |x| <= 2: at most 2.1e-7).
    // Measured: float positions 3.46e-6, normals 5.0e-7, tangents 5.5e-7; double positions 0,
    // normals 7.5e-9, tangents 6.0e-8. The bounds are about 4x the largest of each.
    const float tol = std::is_same_v<T, float> ? 1.5e-5f : 2.5e-7f;
    const float unitTol = std::is_same_v<T, float> ? 2e-6f : 2.5e-7f;
    for (std::size_t i = 0; i < I; ++i) {
        for (std::size_t v = 0; v < V; ++v) {
            const std::size_t at = i * V + v;
            EXPECT_LE(glm::length(out.positions[at] - mesh.positions[v]), tol) << v;
            EXPECT_LE(glm::length(out.normals[at] - mesh.normals[v]), unitTol) << v;
            EXPECT_LE(glm::length(out.tangents[at] - mesh.tangents[v]), unitTol) << v;
        }
    }
}

// A joint scaled to zero (glTF's way to hide a part) has no inverse transpose: its normal rows are
// zero, a vertex bound to it alone gets normal (0,0,0) instead of NaN, and a vertex that also has
// a regular joint takes that joint's normal.
TYPED_TEST(Skinning, SingularJointAddsNothingToNormals) {
    using T = TypeParam;
    TestSkinMesh mesh;
    mesh.vertexCount = 2;
    mesh.influences = 2;
    mesh.positions = {glm::vec3(1, 2, 3), glm::vec3(-1, 0, 2)};
    mesh.normals = {glm::vec3(0, 0, 1), glm::vec3(0, 0, 1)};
    mesh.tangents = {glm::vec4(1, 0, 0, 1), glm::vec4(1, 0, 0, -1)};
    mesh.joints = {0, 0, 0, 1};
    mesh.weights = {1, 0, 0.5f, 0.5f};
    TestSkinPose<T> pose;
    pose.inverseBinds = {Mat4<T>(1), Mat4<T>(1)};
    pose.globals = {BasicVQM<T>(Vec3<T>(1, 0, 0), Quat<T>(1, 0, 0, 0), Mat3<T>(0)),
                    BasicVQM<T>(Vec3<T>(0, 0, 0), Quat<T>(1, 0, 0, 0), diagonal(Vec3<T>(2, 1, 1)))};
    const auto pal = paletteOf(pose, 1);
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) EXPECT_EQ(pal[0].normal[r][c], 0.0f);
    SkinOutputs out(2);
    ASSERT_TRUE(jobFor<T>(mesh, 2, 1, pal, out).run().ok());
    EXPECT_EQ(out.positions[0], glm::vec3(1, 0, 0));
    EXPECT_EQ(out.normals[0], glm::vec3(0));
    EXPECT_EQ(out.tangents[0], glm::vec4(0, 0, 0, 1));
    EXPECT_EQ(out.positions[1], glm::vec3(0.5f * 1 + -1.0f, 0, 1));  // 0.5*(1,0,0) + 0.5*(-2,0,2)
    EXPECT_EQ(out.normals[1], glm::vec3(0, 0, 1));
}

TYPED_TEST(Skinning, EmptyMeshAndZeroInstancesAreValid) {
    using T = TypeParam;
    TestSkinMesh mesh;
    SkinningJob<T> job;
    job.mesh = mesh.view();
    job.jointCount = 3;
    job.instances = 0;
    EXPECT_TRUE(job.run().ok());
    job.instances = 5;
    std::vector<SkinPaletteStd430> pal(15);
    job.palette = pal;
    EXPECT_TRUE(job.run().ok());
}

// Every refusal of validate(): run() returns it and leaves the outputs untouched.
TYPED_TEST(Skinning, ValidateRefusesEveryBadInput) {
    using T = TypeParam;
    const std::size_t J = 5, V = 12, I = 2;
    const SkinScene<T> scene = randomSkinScene<T>(77, J, V, I);
    const auto& [good, pose, pal] = scene;

    struct Case {
        const char* name;
        Errc code;
        const char* says;  // a fragment the message must contain
        std::function<void(TestSkinMesh&, SkinningJob<T>&, SkinOutputs&)> spoil;
    };
    std::vector<SkinPaletteStd430> shortPalette(pal.begin(), pal.end() - 1);
    const std::vector<Case> cases = {
        {"zero influences", Errc::invalid_argument, "influences",
         [](auto& m, auto&, auto&) { m.influences = 0; }},
        {"nine influences", Errc::invalid_argument, "influences",
         [](auto& m, auto&, auto&) {
             m.influences = 9;
             m.joints.resize(m.vertexCount * 9, 0);
             m.weights.resize(m.vertexCount * 9, 1.f);
         }},
        {"short positions", Errc::size_mismatch, "mesh positions",
         [](auto& m, auto&, auto&) { m.positions.pop_back(); }},
        {"short normals", Errc::size_mismatch, "mesh normals",
         [](auto& m, auto&, auto&) { m.normals.pop_back(); }},
        {"short tangents", Errc::size_mismatch, "mesh tangents",
         [](auto& m, auto&, auto&) { m.tangents.pop_back(); }},
        {"short joints", Errc::size_mismatch, "joint indices",
         [](auto& m, auto&, auto&) { m.joints.pop_back(); }},
        {"long weights", Errc::size_mismatch, "weights",
         [](auto& m, auto&, auto&) { m.weights.push_back(1.f); }},
        {"joint index = count", Errc::index_out_of_range, "vertex 5",
         [](auto& m, auto&, auto&) { m.joints[5 * 4 + 2] = 5; }},
        {"joint index with zero weight", Errc::index_out_of_range, "vertex 6",
         [](auto& m, auto&, auto&) {
             m.joints[6 * 4 + 3] = 1000;
             m.weights[6 * 4 + 3] = 0.f;
         }},
        {"negative weight", Errc::invalid_argument, "vertex 7",
         [](auto& m, auto&, auto&) { m.weights[7 * 4 + 1] = -0.25f; }},
        {"NaN weight", Errc::non_finite, "vertex 8",
         [](auto& m, auto&, auto&) { m.weights[8 * 4] = std::nanf(""); }},
        {"infinite weight", Errc::non_finite, "vertex 9",
         [](auto& m, auto&, auto&) { m.weights[9 * 4] = INFINITY; }},
        {"all weights zero", Errc::invalid_argument, "vertex 10",
         [](auto& m, auto&, auto&) {
             for (int k = 0; k < 4; ++k) m.weights[10 * 4 + k] = 0.f;
         }},
        {"weight sum overflows", Errc::non_finite, "vertex 11",
         [](auto& m, auto&, auto&) {
             for (int k = 0; k < 4; ++k) m.weights[11 * 4 + k] = FLT_MAX;
         }},
        {"short palette", Errc::size_mismatch, "palette",
         [&](auto&, auto& job, auto&) { job.palette = shortPalette; }},
        {"palette for another joint count", Errc::size_mismatch, "palette",
         [](auto&, auto& job, auto&) { job.jointCount = 6; }},
        {"short position output", Errc::size_mismatch, "output positions",
         [](auto&, auto& job, auto&) { job.positions = job.positions.first(V * I - 1); }},
        {"short normal output", Errc::size_mismatch, "output normals",
         [](auto&, auto& job, auto&) { job.normals = job.normals.first(V); }},
        {"short tangent output", Errc::size_mismatch, "output tangents",
         [](auto&, auto& job, auto&) { job.tangents = job.tangents.subspan(1); }},
        {"normal output without mesh normals", Errc::invalid_argument, "no normals",
         [](auto& m, auto&, auto&) { m.normals.clear(); }},
        {"tangent output without mesh tangents", Errc::invalid_argument, "no tangents",
         [](auto& m, auto&, auto&) { m.tangents.clear(); }},
        {"outputs overlap", Errc::invalid_argument, "overlap",
         [](auto&, auto& job, auto& o) {
             job.normals = std::span<glm::vec3>(o.positions).subspan(0);
         }},
        {"output over the palette", Errc::invalid_argument, "overlap",
         [](auto&, auto& job, auto&) {
             job.tangents = std::span<glm::vec4>(
                 reinterpret_cast<glm::vec4*>(const_cast<SkinPaletteStd430*>(job.palette.data())),
                 V * I);
         }},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        TestSkinMesh mesh = good;
        SkinOutputs out(V * I);
        SkinOutputs before = out;
        // The overlap-with-palette case writes nothing either: keep a copy of the palette.
        std::vector<SkinPaletteStd430> palCopy = pal;
        SkinningJob<T> job = jobFor<T>(mesh, J, I, palCopy, out);
        c.spoil(mesh, job, out);
        job.mesh = mesh.view();
        // A size-changing spoil on the mesh must keep the view's vertex count.
        job.mesh.vertexCount = V;
        const Status s = job.run();
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, c.code) << s.error().message;
        EXPECT_NE(s.error().message.find(c.says), std::string::npos) << s.error().message;
        EXPECT_EQ(out.positions, before.positions);
        EXPECT_EQ(out.normals, before.normals);
        EXPECT_EQ(out.tangents, before.tangents);
        EXPECT_EQ(0, std::memcmp(palCopy.data(), pal.data(), pal.size() * sizeof(pal[0])));
    }
}

TYPED_TEST(Skinning, MakeSkinPaletteRefusesBadInput) {
    using T = TypeParam;
    Random rng(8);
    const std::size_t J = 3, I = 2;
    auto pose = randomSkinPose<T>(rng, J, I);
    std::vector<SkinPaletteStd430> out(J * I);
    for (auto& e : out) e.affine[0][0] = 42.f;
    const auto untouched = [&] {
        for (const auto& e : out)
            if (e.affine[0][0] != 42.f) return false;
        return true;
    };
    const auto call = [&](const TestSkinPose<T>& p, std::size_t instances,
                          std::span<SkinPaletteStd430> o) {
        return makeSkinPalette<T>(p.globals, p.inverseBinds, instances, o);
    };
    {
        const Status s = call(pose, I + 1, out);
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, Errc::size_mismatch);
    }
    {
        const Status s = call(pose, I, std::span(out).first(J));
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, Errc::size_mismatch);
    }
    {
        auto p = pose;
        p.inverseBinds[1][2][3] = T(0.5);  // bottom row (0, 0, 0.5, 1)
        const Status s = call(p, I, out);
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, Errc::projective_matrix);
        EXPECT_NE(s.error().message.find("joint 1"), std::string::npos) << s.error().message;
    }
    {
        auto p = pose;
        p.inverseBinds[2][3][0] = std::numeric_limits<T>::quiet_NaN();
        const Status s = call(p, I, out);
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, Errc::non_finite);
    }
    {
        auto p = pose;
        p.globals[J + 2] = BasicVQM<T>(typename BasicVQM<T>::Unchecked{},
                                       Vec3<T>(std::numeric_limits<T>::infinity(), 0, 0),
                                       Quat<T>(1, 0, 0, 0), Mat3<T>(1));
        const Status s = call(p, I, out);
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, Errc::non_finite);
        EXPECT_NE(s.error().message.find("joint 2 of instance 1"), std::string::npos)
            << s.error().message;
    }
    if constexpr (std::is_same_v<T, double>) {
        auto p = pose;
        p.globals[1] = BasicVQM<T>(Vec3<T>(0), Quat<T>(1, 0, 0, 0), Mat3<T>(1e30));
        p.inverseBinds[1] = Mat4<T>(1e30);
        p.inverseBinds[1][3][3] = 1;
        const Status s = call(p, I, out);
        ASSERT_FALSE(s.ok());
        EXPECT_EQ(s.error().code, Errc::non_finite);
        EXPECT_NE(s.error().message.find("float"), std::string::npos) << s.error().message;
    }
    EXPECT_TRUE(untouched());
}

// ---- Dual-quaternion skinning with scale (SkinningMethod::dualQuaternion)

// A palette entry from a transform given as [v, q, M] (double), and a DQS job over `pal`.
SkinPaletteStd430 entryOf(const VQMd& t) {
    auto e = makeSkinPaletteEntry<double>(toMatrix(t));
    EXPECT_TRUE(e) << e.error().message;
    return e ? *e : SkinPaletteStd430{};
}
template <typename T>
SkinningJob<T> dqsJobFor(const TestSkinMesh& mesh, std::size_t joints, std::size_t instances,
                         const std::vector<SkinPaletteStd430>& pal, SkinOutputs& out) {
    SkinningJob<T> job = jobFor<T>(mesh, joints, instances, pal, out);
    job.method = SkinningMethod::dualQuaternion;
    return job;
}

// A figure for RecordProperty, in %.3g.
std::string sci(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", x);
    return b;
}

// The Hamilton product by components, for the oracle (not glm's operator*).
Quat<double> hamilton(const Quat<double>& a, const Quat<double>& b) {
    return Quat<double>(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}

// The DQS vertex in double from the joints' known [v, q, M] (not from the palette): Kavan's blend
// of (q, (1/2)(0, v) q) with signs aligned to the heaviest influence, M blended linearly.
struct DqsOracle {
    Vec3<double> position, normal;
};
DqsOracle oracleDqsVertex(const TestSkinMesh& mesh, std::size_t v,
                          const std::vector<VQMd>& joints) {
    const std::uint32_t K = mesh.influences;
    double sum = 0;
    std::uint32_t heaviest = 0;
    for (std::uint32_t k = 0; k < K; ++k) {
        sum += mesh.weights[v * K + k];
        if (mesh.weights[v * K + k] > mesh.weights[v * K + heaviest]) heaviest = k;
    }
    const Quat<double> pivot = joints[mesh.joints[v * K + heaviest]].q();
    double r[4] = {0, 0, 0, 0}, d[4] = {0, 0, 0, 0};
    Mat3<double> M(0.0);
    for (std::uint32_t k = 0; k < K; ++k) {
        const VQMd& j = joints[mesh.joints[v * K + k]];
        const double w = mesh.weights[v * K + k] / sum;
        const Quat<double> q = j.q();
        const double align =
            q.w * pivot.w + q.x * pivot.x + q.y * pivot.y + q.z * pivot.z < 0 ? -w : w;
        const Quat<double> dual = hamilton(Quat<double>(0, j.v().x, j.v().y, j.v().z), q);
        const double qc[4] = {q.w, q.x, q.y, q.z}, dc[4] = {dual.w, dual.x, dual.y, dual.z};
        for (int c = 0; c < 4; ++c) {
            r[c] += align * qc[c];
            d[c] += align * 0.5 * dc[c];
        }
        M += w * j.M();
    }
    const double n = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
    const Quat<double> q(r[0] / n, r[1] / n, r[2] / n, r[3] / n);
    const Quat<double> dq(d[0] / n, d[1] / n, d[2] / n, d[3] / n);
    const Quat<double> t = hamilton(dq, Quat<double>(q.w, -q.x, -q.y, -q.z));
    const Vec3<double> p = M * Vec3<double>(mesh.positions[v]);
    const Quat<double> rotated =
        hamilton(hamilton(q, Quat<double>(0, p.x, p.y, p.z)), Quat<double>(q.w, -q.x, -q.y, -q.z));
    DqsOracle o;
    o.position = Vec3<double>(rotated.x, rotated.y, rotated.z) + 2.0 * Vec3<double>(t.x, t.y, t.z);
    const Vec3<double> nm = glm::transpose(glm::inverse(M)) * Vec3<double>(mesh.normals[v]);
    const Quat<double> nr = hamilton(hamilton(q, Quat<double>(0, nm.x, nm.y, nm.z)),
                                     Quat<double>(q.w, -q.x, -q.y, -q.z));
    o.normal = glm::normalize(Vec3<double>(nr.x, nr.y, nr.z));
    return o;
}

// Random joints [v, q, M] with M symmetric positive definite (a rotated non-uniform scale, so
// fromMatrix recovers it), 1..8 influences: positions and normals against the double oracle.
// The palette is float (entries rounded to 2^-24 relative), the blend in T. Measured: float
// positions 1.1e-6 (1 + |p'|), normals 4.4e-7; double (the palette's rounding alone) 8.2e-8 and
// 8.7e-8. The bounds are about 3.5x those.
TYPED_TEST(Skinning, DualQuaternionMatchesADoubleOracle) {
    using T = TypeParam;
    Random rng(71);
    const std::size_t J = 6, V = 89;
    const double tolP = std::is_same_v<T, float> ? 4e-6 : 3e-7;
    const double tolN = std::is_same_v<T, float> ? 1.5e-6 : 3e-7;
    double worstP = 0, worstN = 0;
    for (std::uint32_t K = 1; K <= kMaxSkinInfluences; ++K) {
        const auto mesh = randomSkinMesh(rng, V, K, J);
        std::vector<VQMd> joints;
        std::vector<SkinPaletteStd430> pal;
        for (std::size_t j = 0; j < J; ++j) {
            const Mat3<double> S = glm::mat3_cast(rng.unitQuat());
            const Mat3<double> M = S * rng.diagonalScale(0.5, 2.0) * glm::transpose(S);
            joints.push_back(VQMd(rng.vec(-3, 3), rng.unitQuat(), 0.5 * (M + glm::transpose(M))));
            pal.push_back(entryOf(joints.back()));
        }
        SkinOutputs out(V);
        const Status st = dqsJobFor<T>(mesh, J, 1, pal, out).run();
        ASSERT_TRUE(st) << st.error().message;
        for (std::size_t v = 0; v < V; ++v) {
            const DqsOracle o = oracleDqsVertex(mesh, v, joints);
            const double eP = glm::length(Vec3<double>(out.positions[v]) - o.position);
            const double eN = glm::length(Vec3<double>(out.normals[v]) - o.normal);
            worstP = std::max(worstP, eP / (1 + glm::length(o.position)));
            worstN = std::max(worstN, eN);
            EXPECT_LE(eP, tolP * (1 + glm::length(o.position))) << "K " << K << " vertex " << v;
            EXPECT_LE(eN, tolN) << "K " << K << " vertex " << v;
        }
    }
    this->RecordProperty("worst_position_error", vqm::test::sci(worstP));
    this->RecordProperty("worst_normal_error", vqm::test::sci(worstN));
}

// One influence a vertex: DQS is that joint's transform, as LBS, under non-uniform scale and a
// reflection (M negative definite keeps it): positions, normals and tangents agree.
TYPED_TEST(Skinning, DualQuaternionOfOneJointEqualsLinearBlendSkinning) {
    using T = TypeParam;
    Random rng(72);
    const std::size_t J = 5, V = 64;
    const auto mesh = randomSkinMesh(rng, V, 1, J);
    std::vector<SkinPaletteStd430> pal;
    for (std::size_t j = 0; j < J; ++j) {
        Mat3<double> M = rng.diagonalScale(0.4, 2.5);
        if (j % 2 == 1) M[0][0] = -M[0][0];  // a mirrored joint
        pal.push_back(entryOf(VQMd(rng.vec(-3, 3), rng.unitQuat(), M)));
    }
    SkinOutputs lbs(V), dqs(V);
    ASSERT_TRUE(jobFor<T>(mesh, J, 1, pal, lbs).run());
    ASSERT_TRUE(dqsJobFor<T>(mesh, J, 1, pal, dqs).run());
    for (std::size_t v = 0; v < V; ++v) {
        const double scale = 1 + glm::length(Vec3<double>(lbs.positions[v]));
        EXPECT_LE(glm::length(Vec3<double>(dqs.positions[v] - lbs.positions[v])), 1e-5 * scale)
            << v;
        EXPECT_LE(glm::length(Vec3<double>(dqs.normals[v] - lbs.normals[v])), 1e-5) << v;
        EXPECT_LE(glm::length(Vec3<double>(glm::vec3(dqs.tangents[v] - lbs.tangents[v]))), 1e-5)
            << v;
        EXPECT_EQ(dqs.tangents[v].w, mesh.tangents[v].w);
    }
}

// The sign alignment: fromMatrix returns the rotation of 170 degrees about x and that of 180
// degrees about (-0.6, 0.8, 0) as quaternions with a negative dot product (checked first, it is
// the premise), so half and half they must blend as q1 - q2, not q1 + q2 (a rotation about 100
// degrees away). Expected: the aligned blend, normalised, applied to (1, 2, 3) by GLM.
TYPED_TEST(Skinning, DualQuaternionAlignsOppositeHemispheres) {
    using T = TypeParam;
    TestSkinMesh mesh;
    mesh.vertexCount = 1;
    mesh.influences = 2;
    mesh.positions = {glm::vec3(1, 2, 3)};
    mesh.normals = {glm::normalize(glm::vec3(1, 0, 1))};
    mesh.tangents = {glm::vec4(glm::normalize(glm::vec3(1, 0, -1)), 1)};
    mesh.joints = {0, 1};
    mesh.weights = {0.5f, 0.5f};
    const VQMd a(Vec3<double>(0),
                 quatAxisAngle(Vec3<double>(1, 0, 0), 170.0 * M_PI / 180.0).value(),
                 Mat3<double>(1));
    const VQMd b(Vec3<double>(0), quatAxisAngle(Vec3<double>(-0.6, 0.8, 0), M_PI).value(),
                 Mat3<double>(1));
    const std::vector<SkinPaletteStd430> pal = {entryOf(a), entryOf(b)};
    const auto qa = fromMatrix(toMatrix(a)), qb = fromMatrix(toMatrix(b));
    ASSERT_TRUE(qa && qb);
    ASSERT_LT(glm::dot(qa->q(), qb->q()), -0.5) << "the premise: opposite hemispheres";
    const Quat<double> aligned = glm::normalize(qa->q() - qb->q());
    const Quat<double> unaligned = glm::normalize(qa->q() + qb->q());
    const Vec3<double> p(1, 2, 3);
    const Vec3<double> expected = aligned * p;
    ASSERT_GT(glm::length(expected - unaligned * p), 1.0) << "the test must tell them apart";
    SkinOutputs out(1);
    ASSERT_TRUE(dqsJobFor<T>(mesh, 2, 1, pal, out).run());
    EXPECT_LE(glm::length(Vec3<double>(out.positions[0]) - expected), 1e-5);
    EXPECT_LE(glm::length(Vec3<double>(out.normals[0]) - aligned * Vec3<double>(mesh.normals[0])),
              1e-6);
}

// A cylinder of radius 1 along x, joint 1 twisted 150 degrees about x against joint 0, the
// weights ramping from joint 0 to joint 1 over x in [0.5, 1.5]: LBS collapses the cross-section
// at the joint (the mean of two rotations 150 degrees apart has radius cos 75 = 0.26), DQS keeps
// every vertex's radius within 5 % (it is a rotation there) and its x unchanged.
TYPED_TEST(Skinning, DualQuaternionKeepsATwistedCylindersRadius) {
    using T = TypeParam;
    TestSkinMesh mesh;
    mesh.influences = 2;
    for (int ring = 0; ring <= 20; ++ring)
        for (int s = 0; s < 24; ++s) {
            const double x = 2.0 * ring / 20, phi = 2 * M_PI * s / 24;
            mesh.positions.push_back(
                glm::vec3(float(x), float(std::cos(phi)), float(std::sin(phi))));
            mesh.normals.push_back(glm::vec3(0.0f, float(std::cos(phi)), float(std::sin(phi))));
            mesh.tangents.push_back(glm::vec4(1, 0, 0, 1));
            const float w1 = float(std::clamp(x - 0.5, 0.0, 1.0));
            mesh.joints.insert(mesh.joints.end(), {0u, 1u});
            mesh.weights.insert(mesh.weights.end(), {1.0f - w1, w1});
        }
    mesh.vertexCount = mesh.positions.size();
    const std::vector<SkinPaletteStd430> pal = {
        entryOf(VQMd()),
        entryOf(VQMd(Vec3<double>(0),
                     quatAxisAngle(Vec3<double>(1, 0, 0), 150.0 * M_PI / 180.0).value(),
                     Mat3<double>(1)))};
    SkinOutputs lbs(mesh.vertexCount), dqs(mesh.vertexCount);
    ASSERT_TRUE(jobFor<T>(mesh, 2, 1, pal, lbs).run());
    ASSERT_TRUE(dqsJobFor<T>(mesh, 2, 1, pal, dqs).run());
    double lbsMin = 2, dqsWorst = 0;
    for (std::size_t v = 0; v < mesh.vertexCount; ++v) {
        const auto radius = [&](const glm::vec3& p) {
            return std::hypot(double(p.y), double(p.z));
        };
        lbsMin = std::min(lbsMin, radius(lbs.positions[v]));
        dqsWorst = std::max(dqsWorst, std::abs(radius(dqs.positions[v]) - 1.0));
        EXPECT_NEAR(dqs.positions[v].x, mesh.positions[v].x, 1e-5f) << v;
    }
    EXPECT_LT(lbsMin, 0.3) << "the LBS collapse this test is about did not happen";
    EXPECT_LE(dqsWorst, 0.05);
    EXPECT_LE(dqsWorst, 1e-5) << "a blend of two rotations about x is a rotation about x";
}

// The method is validated; the device kernel refuses DQS (test_gpu_skinning), the CPU runs it.
TYPED_TEST(Skinning, DualQuaternionUnknownMethodIsRefused) {
    using T = TypeParam;
    const auto scene = randomSkinScene<T>(74, 3, 10, 1);
    SkinOutputs out(10);
    SkinningJob<T> job = jobFor<T>(scene.mesh, 3, 1, scene.palette, out);
    job.method = static_cast<SkinningMethod>(7);
    const Status st = job.run();
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, Errc::invalid_argument);
    EXPECT_NE(st.error().message.find("method"), std::string::npos) << st.error().message;
    EXPECT_EQ(out.positions[0], glm::vec3(-7)) << "a refused job wrote its outputs";
}

}  // namespace
}  // namespace vqm::test
