// vqm_gltf on the CPU: the loader on the five sample models (figures from MANIFEST.md and
// shared/data/validate/gltfcheck.py), sampling and posing against independent double-precision
// 4x4 matrix code written from the glTF formulas, the non-uniform-scale chain of MATH.md 3.12,
// skinning the bind pose back to the rest positions, and every invalid model the loader must
// refuse (files written by the test).
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/skinning.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_gltf_test_support.hpp"
#include "vqm_test_support.hpp"

namespace {

using namespace vqm;
using vqm::gltf::Model;

std::string dataPath(const char* name) {
    return std::string(VQM_SOURCE_DIR) + "/tests/data/" + name;
}

Model loadOrFail(const std::string& path) {
    auto m = gltf::load(path);
    if (!m) ADD_FAILURE() << m.error().message;
    return m ? std::move(*m) : Model{};
}

// ---------------------------------------------------------------------------------------------
// The independent oracle: glTF's formulas in double, as 4x4 matrices. Nothing of vqm's VQM
// algebra, interpolation or hierarchy code is used.

using Mat4d = glm::dmat4;

Mat4d trsMatrix(const glm::dvec3& t, const glm::dvec4& q /* x y z w */, const glm::dvec3& s) {
    const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    const double x = q.x / n, y = q.y / n, z = q.z / n, w = q.w / n;
    Mat4d m(1.0);  // m[col][row]
    m[0][0] = (1 - 2 * (y * y + z * z)) * s.x;
    m[0][1] = (2 * (x * y + z * w)) * s.x;
    m[0][2] = (2 * (x * z - y * w)) * s.x;
    m[1][0] = (2 * (x * y - z * w)) * s.y;
    m[1][1] = (1 - 2 * (x * x + z * z)) * s.y;
    m[1][2] = (2 * (y * z + x * w)) * s.y;
    m[2][0] = (2 * (x * z + y * w)) * s.z;
    m[2][1] = (2 * (y * z - x * w)) * s.z;
    m[2][2] = (1 - 2 * (x * x + y * y)) * s.z;
    m[3][0] = t.x;
    m[3][1] = t.y;
    m[3][2] = t.z;
    return m;
}

glm::dvec4 oracleSlerp(glm::dvec4 a, glm::dvec4 b, double u) {
    double d = glm::dot(a, b);
    if (d < 0) {
        b = -b;
        d = -d;
    }
    if (d > 1.0 - 1e-12) return glm::normalize(a * (1 - u) + b * u);
    const double th = std::acos(std::min(1.0, d));
    return (a * std::sin((1 - u) * th) + b * std::sin(u * th)) / std::sin(th);
}

// Samples one sampler by a linear scan of its keys.
glm::dvec4 oracleSample(const gltf::Sampler& s, double t) {
    const std::size_t c = s.components,
                      per = s.interpolation == gltf::Interpolation::cubicSpline ? 3 : 1;
    const auto key = [&](std::size_t k, std::size_t which) {
        glm::dvec4 v(0.0);
        for (std::size_t i = 0; i < c; ++i) v[int(i)] = s.values[(k * per + which) * c + i];
        return v;
    };
    const std::size_t mid = per == 3 ? 1 : 0, n = s.times.size();
    if (t <= s.times[0]) return key(0, mid);
    if (t >= s.times[n - 1]) return key(n - 1, mid);
    std::size_t k = 0;
    while (!(t >= s.times[k] && t < s.times[k + 1])) ++k;
    const double td = double(s.times[k + 1]) - s.times[k], u = (t - s.times[k]) / td;
    switch (s.interpolation) {
        case gltf::Interpolation::step:
            return key(k, 0);
        case gltf::Interpolation::linear:
            return c == 4 ? oracleSlerp(key(k, 0), key(k + 1, 0), u)
                          : key(k, 0) * (1 - u) + key(k + 1, 0) * u;
        case gltf::Interpolation::cubicSpline:
            return (2 * u * u * u - 3 * u * u + 1) * key(k, 1) +
                   td * (u * u * u - 2 * u * u + u) * key(k, 2) +
                   (-2 * u * u * u + 3 * u * u) * key(k + 1, 1) +
                   td * (u * u * u - u * u) * key(k + 1, 0);
    }
    return {};
}

// Global matrices of every node at clip time t (already clamped/looped), animation -1 = rest.
std::vector<Mat4d> oracleGlobals(const Model& m, int animation, double t) {
    const std::size_t n = m.nodes.size();
    std::vector<glm::dvec3> T(n), S(n);
    std::vector<glm::dvec4> R(n);
    for (std::size_t i = 0; i < n; ++i) {
        T[i] = m.nodes[i].translation;
        S[i] = m.nodes[i].scale;
        const auto& q = m.nodes[i].rotation;
        R[i] = glm::dvec4(q.x, q.y, q.z, q.w);
    }
    if (animation >= 0) {
        const auto& a = m.animations[std::size_t(animation)];
        for (const auto& ch : a.channels) {
            const glm::dvec4 v = oracleSample(a.samplers[std::size_t(ch.sampler)], t);
            const std::size_t i = std::size_t(ch.node);
            if (ch.path == gltf::Path::translation) T[i] = glm::dvec3(v);
            if (ch.path == gltf::Path::scale) S[i] = glm::dvec3(v);
            if (ch.path == gltf::Path::rotation) R[i] = v;
        }
    }
    std::vector<Mat4d> local(n), global(n);
    std::vector<char> done(n, 0);
    for (std::size_t i = 0; i < n; ++i)
        local[i] = m.nodes[i].fromMatrix ? m.nodes[i].matrix : trsMatrix(T[i], R[i], S[i]);
    std::function<const Mat4d&(std::size_t)> g = [&](std::size_t i) -> const Mat4d& {
        if (!done[i]) {
            const int p = m.nodes[i].parent;
            global[i] = p < 0 ? local[i] : g(std::size_t(p)) * local[i];
            done[i] = 1;
        }
        return global[i];
    };
    for (std::size_t i = 0; i < n; ++i) g(i);
    return global;
}

double maxAbs(const Mat4d& a) {
    double r = 0;
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) r = std::max(r, std::abs(a[c][k]));
    return r;
}

// |a - b|_max relative to max(1, |b|_max).
double matrixError(const Mat4d& a, const Mat4d& b) {
    double r = 0;
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) r = std::max(r, std::abs(a[c][k] - b[c][k]));
    return r / std::max(1.0, maxAbs(b));
}

// ---------------------------------------------------------------------------------------------
// The loader on the sample models.

struct Expected {
    const char* file;
    std::size_t nodes, vertices, indices, joints, animations, channels;
    double start, end;
    bool normals;
};

const Expected kModels[] = {
    {"RiggedSimple.glb", 5, 160, 564, 2, 1, 3, 0.0417, 2.0833, true},
    {"RiggedSimple.gltf", 5, 160, 564, 2, 1, 3, 0.0417, 2.0833, true},
    {"RiggedFigure.glb", 22, 370, 768, 19, 1, 57, 0.0, 1.25, true},
    {"CesiumMan.glb", 22, 3273, 14016, 19, 1, 57, 0.0417, 2.0, true},
    {"Fox.glb", 26, 1728, 1728, 24, 3, 21, 0.0, 3.4167, false},
};

TEST(gltf_load, SampleModelsMatchTheManifest) {
    for (const Expected& e : kModels) {
        SCOPED_TRACE(e.file);
        const Model m = loadOrFail(dataPath(e.file));
        ASSERT_EQ(m.nodes.size(), e.nodes);
        ASSERT_EQ(m.skins.size(), 1u);
        EXPECT_EQ(m.skins[0].joints.size(), e.joints);
        EXPECT_EQ(m.skins[0].inverseBindMatrices.size(), e.joints);
        ASSERT_EQ(m.primitives.size(), 1u);
        const auto& p = m.primitives[0];
        EXPECT_EQ(p.vertexCount, e.vertices);
        EXPECT_EQ(p.positions.size(), e.vertices);
        EXPECT_EQ(p.indices.size(), e.indices);
        EXPECT_EQ(p.normals.size(), e.normals ? e.vertices : 0u);
        EXPECT_EQ(p.influencesPerVertex, 4u);
        // gltfcheck.py: the largest JOINTS_0 index is the last joint.
        EXPECT_EQ(*std::max_element(p.joints.begin(), p.joints.end()), e.joints - 1);
        ASSERT_EQ(m.animations.size(), e.animations);
        EXPECT_EQ(m.animations[0].channels.size(), e.channels);
        EXPECT_NEAR(m.animations[0].start, e.start, 1e-4);
        EXPECT_NEAR(m.animations[0].end, e.end, 1e-4);
        for (std::size_t v = 0; v < p.vertexCount; ++v) {
            float sum = 0;
            for (std::uint32_t k = 0; k < 4; ++k) sum += p.weights[v * 4 + k];
            ASSERT_NEAR(sum, 1.0f, 2e-2f) << "vertex " << v;
        }
    }
}

TEST(gltf_load, CesiumManBoundingBoxAndFoxClips) {
    const Model m = loadOrFail(dataPath("CesiumMan.glb"));
    ASSERT_EQ(m.primitives.size(), 1u);
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const auto& p : m.primitives[0].positions) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    EXPECT_NEAR(lo.x, -0.131, 1e-3);
    EXPECT_NEAR(lo.y, -0.569, 1e-3);
    EXPECT_NEAR(lo.z, 0.0, 1e-3);
    EXPECT_NEAR(hi.x, 0.181, 1e-3);
    EXPECT_NEAR(hi.y, 0.569, 1e-3);
    EXPECT_NEAR(hi.z, 1.507, 1e-3);
    EXPECT_EQ(m.skins[0].skeleton, 3);

    const Model fox = loadOrFail(dataPath("Fox.glb"));
    ASSERT_EQ(fox.animations.size(), 3u);
    const char* names[] = {"Survey", "Walk", "Run"};
    const double ends[] = {3.4167, 0.7083, 1.1583};
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(fox.animations[std::size_t(a)].name, names[a]);
        EXPECT_NEAR(fox.animations[std::size_t(a)].end, ends[a], 1e-4);
    }
    EXPECT_EQ(fox.skins[0].skeleton, 2);
}

TEST(gltf_load, RiggedFigureRootIsAMatrixNode) {
    const Model m = loadOrFail(dataPath("RiggedFigure.glb"));
    std::size_t matrices = 0;
    for (const auto& n : m.nodes)
        if (n.fromMatrix) {
            ++matrices;
            EXPECT_LT(matrixError(n.local.toMatrix(), n.matrix), 1e-12);
        }
    EXPECT_GE(matrices, 1u);
}

TEST(gltf_load, EmbeddedGltfAndGlbGiveIdenticalData) {
    const Model a = loadOrFail(dataPath("RiggedSimple.glb"));
    const Model b = loadOrFail(dataPath("RiggedSimple.gltf"));
    ASSERT_EQ(a.nodes.size(), b.nodes.size());
    for (std::size_t i = 0; i < a.nodes.size(); ++i) {
        EXPECT_EQ(a.nodes[i].name, b.nodes[i].name);
        EXPECT_EQ(a.nodes[i].parent, b.nodes[i].parent);
        // The two files print the same TRS numbers in JSON text, to the last digit or so.
        EXPECT_LT(matrixError(a.nodes[i].local.toMatrix(), b.nodes[i].local.toMatrix()), 1e-15);
    }
    ASSERT_EQ(a.primitives.size(), b.primitives.size());
    const auto &p = a.primitives[0], &q = b.primitives[0];
    EXPECT_EQ(p.positions, q.positions);
    EXPECT_EQ(p.normals, q.normals);
    EXPECT_EQ(p.joints, q.joints);
    EXPECT_EQ(p.weights, q.weights);
    EXPECT_EQ(p.indices, q.indices);
    EXPECT_EQ(a.skins[0].inverseBindMatrices, b.skins[0].inverseBindMatrices);
    ASSERT_EQ(a.animations.size(), b.animations.size());
    for (std::size_t s = 0; s < a.animations[0].samplers.size(); ++s) {
        EXPECT_EQ(a.animations[0].samplers[s].times, b.animations[0].samplers[s].times);
        EXPECT_EQ(a.animations[0].samplers[s].values, b.animations[0].samplers[s].values);
    }
}

// ---------------------------------------------------------------------------------------------
// Sampling and posing against the oracle.

TEST(gltf_pose, CpuPoseMatchesMatrixOracleAtSeveralTimesOfEveryClip) {
    for (const Expected& e : kModels) {
        SCOPED_TRACE(e.file);
        const Model m = loadOrFail(dataPath(e.file));
        for (int a = -1; a < int(m.animations.size()); ++a) {
            const double start = a < 0 ? 0 : m.animations[std::size_t(a)].start;
            const double end = a < 0 ? 0 : m.animations[std::size_t(a)].end;
            for (double f : {-0.5, 0.0, 0.13, 0.25, 0.5, 0.77, 0.999, 1.0, 1.7}) {
                const double t = start + f * (end - start);
                for (auto mode : {gltf::TimeMode::clamp, gltf::TimeMode::loop}) {
                    auto pose = gltf::poseNodes(m, {a, t}, mode);
                    ASSERT_TRUE(pose) << pose.error().message;
                    const double ct =
                        a < 0 ? 0 : gltf::clipTime(m.animations[std::size_t(a)], t, mode);
                    if (a >= 0 && mode == gltf::TimeMode::clamp) {
                        EXPECT_DOUBLE_EQ(ct, std::clamp(t, start, end));
                    }
                    const auto want = oracleGlobals(m, a, ct);
                    for (std::size_t n = 0; n < m.nodes.size(); ++n)
                        ASSERT_LT(matrixError(pose->models[n].toMatrix(), want[n]), 1e-9)
                            << "animation " << a << " t " << t << " node " << n;
                    // Joint matrices: global * inverse bind.
                    const auto& skin = m.skins[0];
                    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
                        const Mat4d jm =
                            gltf::jointMatrix(m, 0, j, pose->models[std::size_t(skin.joints[j])]);
                        ASSERT_LT(matrixError(jm, want[std::size_t(skin.joints[j])] *
                                                      skin.inverseBindMatrices[j]),
                                  1e-9);
                    }
                }
            }
        }
    }
}

TEST(gltf_pose, LoopWrapsIntoTheClipAndClampHoldsTheEnds) {
    gltf::Animation a;
    a.start = 1.0;
    a.end = 3.0;
    EXPECT_DOUBLE_EQ(gltf::clipTime(a, 0.0, gltf::TimeMode::clamp), 1.0);
    EXPECT_DOUBLE_EQ(gltf::clipTime(a, 5.0, gltf::TimeMode::clamp), 3.0);
    EXPECT_DOUBLE_EQ(gltf::clipTime(a, 2.5, gltf::TimeMode::clamp), 2.5);
    EXPECT_DOUBLE_EQ(gltf::clipTime(a, 3.5, gltf::TimeMode::loop), 1.5);
    EXPECT_DOUBLE_EQ(gltf::clipTime(a, 0.5, gltf::TimeMode::loop), 2.5);
    EXPECT_DOUBLE_EQ(gltf::clipTime(a, 7.25, gltf::TimeMode::loop), 1.25);
}

// Layers (sampleBlendedLocals) on Fox's three clips: a layer of weight 0 changes nothing, one
// layer is its clip's sample, instance i samples every layer i * DT later, all weights 0 give the
// rest pose, and a blend of Walk and Run lies between them (translation on the segment); bad
// layers are refused with the layer named.
TEST(gltf_pose, BlendedLayersAgreeWithTheirClips) {
    const Model fox = loadOrFail(dataPath("Fox.glb"));
    const std::size_t N = fox.nodes.size();
    const auto sample = [&](std::int32_t animation, double time) {
        std::vector<VQMd> l(N);
        const gltf::PoseRequest r{animation, time};
        EXPECT_TRUE(gltf::sampleLocals(fox, std::span(&r, 1), gltf::TimeMode::loop, l));
        return l;
    };
    const auto blend = [&](std::vector<gltf::PoseLayer> layers, std::size_t instances = 1,
                           double dt = 0) {
        std::vector<VQMd> l(N * instances);
        const Status st =
            gltf::sampleBlendedLocals(fox, layers, instances, dt, gltf::TimeMode::loop, l);
        EXPECT_TRUE(st) << st.error().message;
        return l;
    };
    const auto near = [](const VQMd& a, const VQMd& b, double tol) {
        return glm::length(a.v() - b.v()) <= tol * (1 + glm::length(b.v())) &&
               std::abs(std::abs(glm::dot(a.q(), b.q())) - 1) <= tol &&
               glm::length(a.M()[0] - b.M()[0]) + glm::length(a.M()[1] - b.M()[1]) +
                       glm::length(a.M()[2] - b.M()[2]) <=
                   tol;
    };
    const auto walk = sample(1, 0.4), run = sample(2, 0.2), rest = sample(-1, 0);
    const auto onlyWalk = blend({{1, 0.4, 0.7}, {2, 0.2, 0.0}});
    const auto both = blend({{1, 0.4, 1.0}, {2, 0.2, 3.0}});
    const auto weightless = blend({{1, 0.4, 0.0}, {2, 0.2, 0.0}});
    const auto shifted = blend({{1, 0.1, 1.0}}, 4, 0.1);  // instance 3 at 0.4
    std::size_t differs = 0;
    for (std::size_t n = 0; n < N; ++n) {
        SCOPED_TRACE("node " + std::to_string(n));
        EXPECT_TRUE(near(onlyWalk[n], walk[n], 1e-14));
        EXPECT_EQ(weightless[n].v(), rest[n].v());  // exactly the rest transform
        EXPECT_EQ(weightless[n].q(), rest[n].q());
        EXPECT_EQ(weightless[n].M(), rest[n].M());
        EXPECT_TRUE(near(shifted[3 * N + n], walk[n], 1e-14));
        // v = (1 walk + 3 run) / 4: on the segment, a quarter of the way from run to walk.
        EXPECT_LE(glm::length(both[n].v() - (0.25 * walk[n].v() + 0.75 * run[n].v())),
                  1e-12 * (1 + glm::length(run[n].v())));
        differs += !near(both[n], run[n], 1e-6);
    }
    EXPECT_GT(differs, 0u) << "the blend of Walk and Run should not be Run";

    std::vector<VQMd> l(N);
    const std::vector<gltf::PoseLayer> five(5, gltf::PoseLayer{1, 0.0, 1.0});
    Status st = gltf::sampleBlendedLocals(fox, five, 1, 0, gltf::TimeMode::clamp, l);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, Errc::invalid_argument);
    const std::vector<gltf::PoseLayer> missing = {{1, 0.0, 1.0}, {9, 0.0, 1.0}};
    st = gltf::sampleBlendedLocals(fox, missing, 1, 0, gltf::TimeMode::clamp, l);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, Errc::index_out_of_range);
    EXPECT_NE(st.error().message.find("blend layer 1"), std::string::npos) << st.error().message;
    const std::vector<gltf::PoseLayer> negative = {{1, 0.0, -1.0}};
    st = gltf::sampleBlendedLocals(fox, negative, 1, 0, gltf::TimeMode::clamp, l);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, Errc::invalid_argument);
}

// The synthetic triangle's clip with each interpolation, against the oracle and known values.
TEST(gltf_pose, StepLinearAndCubicSplineOnASyntheticClip) {
    const std::string dir = test::tempDir("vqm_gltf");
    for (const char* interp : {"LINEAR", "STEP", "CUBICSPLINE"}) {
        SCOPED_TRACE(interp);
        test::SkinnedTriangle tri;
        tri.interpolation = interp;
        const std::string path = dir + "/interp_" + interp + ".gltf";
        test::writeBytes(path, tri.build().gltf());
        const Model m = loadOrFail(path);
        ASSERT_EQ(m.animations.size(), 1u);
        for (double t : {0.0, 0.25, 0.5, 0.9, 1.0}) {
            auto pose = gltf::poseNodes(m, {0, t}, gltf::TimeMode::clamp);
            ASSERT_TRUE(pose) << pose.error().message;
            const auto want = oracleGlobals(m, 0, t);
            for (std::size_t n = 0; n < m.nodes.size(); ++n)
                EXPECT_LT(matrixError(pose->models[n].toMatrix(), want[n]), 1e-12) << t;
            // The child's rotation about z: 90 degrees at 0 to 180 at 1.
            const Vec3<double> x = pose->locals[1].q() * Vec3<double>(1, 0, 0);
            const double angle = std::atan2(x.y, x.x) * 180 / M_PI;
            const double wantAngle = std::string(interp) == "STEP"     ? (t < 1 ? 90.0 : 180.0)
                                     : std::string(interp) == "LINEAR" ? 90.0 + 90.0 * t
                                                                       : -1.0;
            if (wantAngle > 0) {
                EXPECT_NEAR(std::abs(angle), wantAngle, 1e-4) << t;
            }
        }
    }
}

// Rotation keys whose signs alternate (q, -q', q'', ...): every neighbouring pair has a negative
// dot product, so LINEAR must take the shortest arc (glTF 2.0, 3.11: slerp after negating one
// key), STEP must hold the key as written and CUBICSPLINE must use the values as written (no
// sign flips) and normalise. Node 0 turns about z by 50 degrees a second, so its LINEAR pose is
// also known in closed form; node 1 (its child) turns about a tilted axis.
TEST(gltf_pose, AlternatingSignRotationKeysInEveryInterpolation) {
    const auto key = [](glm::dvec3 axis, double degrees, double sign) {
        const glm::dvec3 a = glm::normalize(axis) * std::sin(degrees * M_PI / 360.0);
        return std::vector<float>{float(sign * a.x), float(sign * a.y), float(sign * a.z),
                                  float(sign * std::cos(degrees * M_PI / 360.0))};
    };
    const std::string dir = test::tempDir("vqm_gltf");
    for (const char* interp : {"LINEAR", "STEP", "CUBICSPLINE"}) {
        SCOPED_TRACE(interp);
        const bool cubic = std::string(interp) == "CUBICSPLINE";
        test::GltfBuilder g;
        g.json["nodes"] =
            nlohmann::json::array({{{"name", "spin"}, {"children", {1}}},
                                   {{"name", "tilt"}, {"translation", {1.0, 0.0, 0.0}}}});
        g.json["scenes"] = nlohmann::json::array({{{"nodes", {0}}}});
        const int in = g.floats({0.0f, 1.0f, 2.0f, 3.0f}, "SCALAR", 1);
        std::vector<int> outs;
        for (const glm::dvec3& axis : {glm::dvec3(0, 0, 1), glm::dvec3(1, -2, 3)}) {
            std::vector<float> rot;
            for (int k = 0; k < 4; ++k) {
                const double sign = k % 2 == 0 ? 1.0 : -1.0;
                const auto v = key(axis, 50.0 * k, sign);
                // CUBICSPLINE: in-tangent, value, out-tangent (signed like the value, and
                // different, so that taking one for the other shows).
                const std::vector<float> tin{float(0.1 * sign), float(-0.05 * sign), 0.0f,
                                             float(0.02 * sign)};
                const std::vector<float> tout{float(-0.03 * sign), float(0.08 * sign),
                                              float(0.04 * sign), 0.0f};
                if (cubic) rot.insert(rot.end(), tin.begin(), tin.end());
                rot.insert(rot.end(), v.begin(), v.end());
                if (cubic) rot.insert(rot.end(), tout.begin(), tout.end());
            }
            outs.push_back(g.floats(rot, "VEC4", 4));
        }
        g.json["animations"] = nlohmann::json::array(
            {{{"name", "signs"},
              {"samplers",
               {{{"input", in}, {"output", outs[0]}, {"interpolation", interp}},
                {{"input", in}, {"output", outs[1]}, {"interpolation", interp}}}},
              {"channels",
               {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "rotation"}}}},
                {{"sampler", 1}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}}});
        const std::string path = dir + "/signs_" + interp + ".gltf";
        test::writeBytes(path, g.gltf());
        const Model m = loadOrFail(path);
        ASSERT_EQ(m.animations.size(), 1u);
        for (double t = 0.0; t <= 3.0; t += 0.125) {
            auto pose = gltf::poseNodes(m, {0, t}, gltf::TimeMode::clamp);
            ASSERT_TRUE(pose) << pose.error().message;
            const auto want = oracleGlobals(m, 0, t);
            for (std::size_t n = 0; n < m.nodes.size(); ++n)
                EXPECT_LT(matrixError(pose->models[n].toMatrix(), want[n]), 1e-12) << t;
            if (std::string(interp) != "LINEAR") continue;
            // The shortest arc about z: 50 t degrees, never the 360 - 50 degree way round.
            const Vec3<double> x = pose->locals[0].q() * Vec3<double>(1, 0, 0);
            EXPECT_NEAR(x.x, std::cos(50.0 * t * M_PI / 180.0), 1e-6) << t;
            EXPECT_NEAR(x.y, std::sin(50.0 * t * M_PI / 180.0), 1e-6) << t;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// MATH.md 3.12: a non-uniformly scaled parent and a rotated child.

TEST(gltf_pose, NonUniformScaleParentWithRotatedChildIsExactWhereTrsIsNot) {
    test::GltfBuilder g;
    g.json["nodes"] = nlohmann::json::array(
        {{{"name", "parent"},
          {"scale", {3.0, 1.0, 0.5}},
          {"translation", {1.0, 2.0, 3.0}},
          {"children", {1}}},
         {{"name", "child"},
          {"rotation", {0.0, 0.0, 0.3826834323650898, 0.9238795325112867}},
          {"translation", {0.5, 0.0, 0.0}},
          {"children", {2}}},
         {{"name", "grandchild"}, {"rotation", {0.5, 0.5, 0.5, 0.5}}, {"scale", {1.0, 2.0, 1.0}}}});
    const std::string path = test::tempDir("vqm_gltf") + "/shear.gltf";
    test::writeBytes(path, g.gltf());
    const Model m = loadOrFail(path);
    auto pose = gltf::poseNodes(m, {-1, 0.0}, gltf::TimeMode::clamp);
    ASSERT_TRUE(pose) << pose.error().message;
    const auto want = oracleGlobals(m, -1, 0.0);
    // What an engine storing translation + quaternion + vec3 scale computes: t = tp + Rp (sp *
    // tc), r = rp rc, s = sp * sc.
    struct Trs {
        glm::dvec3 t;
        glm::dquat r;
        glm::dvec3 s;
    };
    std::vector<Trs> trs;
    for (const auto& n : m.nodes) {
        Trs local{n.translation, n.rotation, n.scale};
        if (n.parent < 0) {
            trs.push_back(local);
            continue;
        }
        const Trs& p = trs[std::size_t(n.parent)];
        trs.push_back({p.t + p.r * (p.s * local.t), p.r * local.r, p.s * local.s});
    }
    test::Random rnd(12);
    double vqmErr = 0, trsErr = 0;
    for (int k = 0; k < 100; ++k) {
        const Vec3<double> r = rnd.vec(-2, 2);
        for (std::size_t n = 1; n < 3; ++n) {
            const glm::dvec4 w = want[n] * glm::dvec4(r, 1.0);
            vqmErr = std::max(vqmErr, glm::length(pose->models[n] * r - glm::dvec3(w)));
            const glm::dvec3 viaTrs = trs[n].t + trs[n].r * (trs[n].s * r);
            trsErr = std::max(trsErr, glm::length(viaTrs - glm::dvec3(w)));
        }
    }
    EXPECT_LT(vqmErr, 1e-12);
    EXPECT_GT(trsErr, 0.1);  // the rotated non-uniform scale is a shear TRS cannot hold
}

// ---------------------------------------------------------------------------------------------
// Skinning (vqm::SkinningJob, the CPU reference) of the loaded meshes.

std::vector<glm::vec3> skinCpu(const Model& m, const gltf::SkinnedPrimitive& p,
                               const std::vector<VQMd>& nodeModels,
                               std::vector<glm::vec3>* normals = nullptr) {
    const auto& skin = m.skins[std::size_t(p.skin)];
    std::vector<VQMd> globals(skin.joints.size());
    EXPECT_TRUE(gltf::gatherJointGlobals<double>(m, p.skin, nodeModels, 1, globals));
    std::vector<SkinPaletteStd430> palette(skin.joints.size());
    const Status s = makeSkinPalette<double>(globals, skin.inverseBindMatrices, 1, palette);
    EXPECT_TRUE(s) << (s ? "" : s.error().message);
    std::vector<glm::vec3> out(p.vertexCount), nout(normals ? p.vertexCount : 0);
    SkinningJob<double> job;
    job.mesh = p.view();
    job.jointCount = skin.joints.size();
    job.palette = palette;
    job.positions = out;
    if (normals) job.normals = nout;
    const Status r = job.run();
    EXPECT_TRUE(r) << (r ? "" : r.error().message);
    if (normals) *normals = nout;
    return out;
}

TEST(gltf_skin, BindPoseSkinsToTheRestPositions) {
    // The synthetic triangle's clip starts in the bind pose; so does the rest pose of each sample
    // model whose inverse bind matrices invert its rest globals (checked, then skinned).
    const std::string path = test::tempDir("vqm_gltf") + "/bind.glb";
    test::writeBytes(path, test::SkinnedTriangle{}.build().glb());
    const Model tri = loadOrFail(path);
    ASSERT_EQ(tri.primitives.size(), 1u);
    auto pose = gltf::poseNodes(tri, {0, 0.0}, gltf::TimeMode::clamp);
    ASSERT_TRUE(pose);
    const auto skinned = skinCpu(tri, tri.primitives[0], pose->models);
    for (std::size_t v = 0; v < skinned.size(); ++v)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(skinned[v][c], tri.primitives[0].positions[v][c], 1e-6);
    // Later in the clip the child joint's vertex moves: the test can fail.
    auto later = gltf::poseNodes(tri, {0, 1.0}, gltf::TimeMode::clamp);
    const auto moved = skinCpu(tri, tri.primitives[0], later->models);
    EXPECT_GT(glm::length(moved[1] - tri.primitives[0].positions[1]), 0.5f);
    // The mesh node's own transform (translation 100) is ignored: output stays near the joints.
    for (const auto& p : moved) EXPECT_LT(std::abs(p.x), 5.0f);

    // Fox's rest pose is its bind pose (its inverse bind matrices invert the rest globals; the
    // COLLADA2GLTF models' do not, their joints sit under a Z-up root rotation), so it skins to
    // its rest positions.
    const Model fox = loadOrFail(dataPath("Fox.glb"));
    auto rest = gltf::poseNodes(fox, {-1, 0.0}, gltf::TimeMode::clamp);
    ASSERT_TRUE(rest);
    double worst = 0;
    for (std::size_t j = 0; j < fox.skins[0].joints.size(); ++j)
        worst = std::max(
            worst, matrixError(gltf::jointMatrix(fox, 0, j,
                                                 rest->models[std::size_t(fox.skins[0].joints[j])]),
                               Mat4d(1.0)));
    EXPECT_LT(worst, 1e-4);
    const auto& p = fox.primitives[0];
    const auto out = skinCpu(fox, p, rest->models);
    double scale = 1;
    for (const auto& q : p.positions) scale = std::max(scale, double(glm::length(q)));
    for (std::size_t v = 0; v < p.vertexCount; ++v)
        ASSERT_LT(glm::length(out[v] - p.positions[v]), 1e-4 * scale) << "vertex " << v;
    // And a Fox clip does move it.
    auto walk = gltf::poseNodes(fox, {1, 0.3}, gltf::TimeMode::clamp);
    const auto walked = skinCpu(fox, p, walk->models);
    double furthest = 0;
    for (std::size_t v = 0; v < p.vertexCount; ++v)
        furthest = std::max(furthest, double(glm::length(walked[v] - p.positions[v])));
    EXPECT_GT(furthest, 1e-2 * scale);
}

TEST(gltf_skin, CpuSkinningMatchesMatrixOracle) {
    for (const char* file : {"RiggedSimple.glb", "CesiumMan.glb", "Fox.glb"}) {
        SCOPED_TRACE(file);
        const Model m = loadOrFail(dataPath(file));
        const auto& p = m.primitives[0];
        const auto& a = m.animations[0];
        for (double f : {0.1, 0.5, 0.9}) {
            const double t = a.start + f * (a.end - a.start);
            auto pose = gltf::poseNodes(m, {0, t}, gltf::TimeMode::clamp);
            ASSERT_TRUE(pose);
            const auto out = skinCpu(m, p, pose->models);
            const auto globals = oracleGlobals(m, 0, t);
            double scale = 1, worst = 0;
            for (std::size_t v = 0; v < p.vertexCount; ++v) {
                Mat4d blend(0.0);
                double wsum = 0;
                for (std::uint32_t k = 0; k < p.influencesPerVertex; ++k) {
                    const std::size_t j = p.joints[v * p.influencesPerVertex + k];
                    const double w = p.weights[v * p.influencesPerVertex + k];
                    blend += w * (globals[std::size_t(m.skins[0].joints[j])] *
                                  m.skins[0].inverseBindMatrices[j]);
                    wsum += w;
                }
                const glm::dvec3 want =
                    glm::dvec3(blend * glm::dvec4(glm::dvec3(p.positions[v]), 1.0)) / wsum;
                scale = std::max(scale, glm::length(want));
                worst = std::max(worst, glm::length(glm::dvec3(out[v]) - want));
            }
            EXPECT_LT(worst, 1e-5 * scale) << "t " << t;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Invalid models: one clear error each.

TEST(gltf_load, EveryInvalidModelIsRefusedWithOneClearLine) {
    const std::string dir = test::tempDir("vqm_gltf");
    for (const test::BrokenModel& b : test::brokenModels()) {
        SCOPED_TRACE(b.name);
        const std::string path = test::writeBrokenModel(dir, b);
        auto m = gltf::load(path);
        ASSERT_FALSE(m);
        EXPECT_EQ(m.error().code, b.code) << m.error().message;
        EXPECT_NE(m.error().message.find(b.says), std::string::npos) << m.error().message;
        EXPECT_EQ(m.error().message.find('\n'), std::string::npos) << m.error().message;
        EXPECT_EQ(m.error().message.rfind(path, 0), 0u) << m.error().message;
    }
}

TEST(gltf_load, ValidSyntheticVariantsLoad) {
    const std::string dir = test::tempDir("vqm_gltf");
    // External buffer beside the .gltf.
    auto g = test::SkinnedTriangle{}.build();
    test::writeBytes(dir + "/ext.bin", g.bin);
    test::writeBytes(dir + "/ext.gltf", g.gltf("ext.bin"));
    const Model ext = loadOrFail(dir + "/ext.gltf");
    ASSERT_EQ(ext.primitives.size(), 1u);
    EXPECT_EQ(ext.primitives[0].positions[1], glm::vec3(1, 1, 0));

    // Normalized u16 weights, u16 joints, a strided POSITION view, JOINTS_1/WEIGHTS_1 (8
    // influences), and a sparse POSITION substitution.
    auto h = test::SkinnedTriangle{}.build();
    const std::vector<std::uint16_t> j16{0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0};
    const std::vector<std::uint16_t> w16{65535, 0, 0, 0, 65535, 0, 0, 0, 32768, 0, 0, 0};
    const std::vector<std::uint8_t> j1{0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0};
    const std::vector<std::uint8_t> w1{0, 0, 0, 0, 0, 0, 0, 0, 255, 0, 0, 0};
    const int aj = h.accessor(j16, 5123, "VEC4", 4);
    const int aw = h.accessor(w16, 5123, "VEC4", 4, true);
    const int aj1 = h.accessor(j1, 5121, "VEC4", 4);
    const int aw1 = h.accessor(w1, 5121, "VEC4", 4, true);
    // POSITION interleaved with padding: stride 16.
    const std::vector<float> strided{0, 0, 0, 9, 1, 1, 0, 9, 1, 0, 0.5f, 9};
    const int sv = h.view(test::GltfBuilder::bytesOf(strided), 16);
    const std::vector<std::uint16_t> sidx{2};
    const std::vector<float> sval{2, 0, 0.5f};
    const int siv = h.view(test::GltfBuilder::bytesOf(sidx));
    const int svv = h.view(test::GltfBuilder::bytesOf(sval));
    h.json["accessors"].push_back({{"bufferView", sv},
                                   {"componentType", 5126},
                                   {"count", 3},
                                   {"type", "VEC3"},
                                   {"sparse",
                                    {{"count", 1},
                                     {"indices", {{"bufferView", siv}, {"componentType", 5123}}},
                                     {"values", {{"bufferView", svv}}}}}});
    const int ap = int(h.json["accessors"].size()) - 1;
    auto& attrs = h.json["meshes"][0]["primitives"][0]["attributes"];
    attrs = {{"POSITION", ap},
             {"JOINTS_0", aj},
             {"WEIGHTS_0", aw},
             {"JOINTS_1", aj1},
             {"WEIGHTS_1", aw1}};
    test::writeBytes(dir + "/variants.gltf", h.gltf());
    const Model v = loadOrFail(dir + "/variants.gltf");
    ASSERT_EQ(v.primitives.size(), 1u);
    const auto& p = v.primitives[0];
    EXPECT_EQ(p.influencesPerVertex, 8u);
    EXPECT_EQ(p.positions[1], glm::vec3(1, 1, 0));
    EXPECT_EQ(p.positions[2], glm::vec3(2, 0, 0.5f));  // the sparse substitution
    EXPECT_FLOAT_EQ(p.weights[0], 1.0f);
    EXPECT_FLOAT_EQ(p.weights[16], 32768.0f / 65535.0f);
    EXPECT_FLOAT_EQ(p.weights[20], 1.0f);  // WEIGHTS_1 of vertex 2
    EXPECT_EQ(p.joints[20], 1u);
}

// Strips and fans (glTF modes 5 and 6) become triangle lists that keep the first triangle's
// winding (glTF 2.0, 3.7.2.1), indexed or not; points and lines have no faces (a warning); an
// index past the vertices is refused in a strip as in a list.
TEST(gltf_load, StripsAndFansAreTriangulatedWithTheFirstTrianglesWinding) {
    const std::string dir = test::tempDir("vqm_gltf");
    test::SkinnedTriangle five;
    five.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0};
    five.joints.assign(20, 0);
    five.weights.clear();
    for (int v = 0; v < 5; ++v) five.weights.insert(five.weights.end(), {1, 0, 0, 0});
    const auto load = [&](const test::SkinnedTriangle& t, const char* name) {
        test::writeBytes(dir + "/" + name, t.build().gltf());
        return loadOrFail(dir + "/" + name);
    };
    struct Case {
        int mode;
        std::vector<std::uint16_t> indices;
        std::vector<std::uint32_t> triangles;
    };
    const std::vector<Case> cases = {
        {5, {0, 1, 2, 3, 4}, {0, 1, 2, 1, 3, 2, 2, 3, 4}},
        {5, {}, {0, 1, 2, 1, 3, 2, 2, 3, 4}},
        {5, {4, 3, 2, 1}, {4, 3, 2, 3, 1, 2}},
        {6, {0, 1, 2, 3, 4}, {1, 2, 0, 2, 3, 0, 3, 4, 0}},
        {6, {}, {1, 2, 0, 2, 3, 0, 3, 4, 0}},
        {5, {0, 1}, {}},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE("mode " + std::to_string(c.mode) + ", " + std::to_string(c.indices.size()) +
                     " indices");
        test::SkinnedTriangle t = five;
        t.mode = c.mode;
        t.indices = c.indices;
        const Model m = load(t, "strip.gltf");
        ASSERT_EQ(m.primitives.size(), 1u);
        EXPECT_EQ(m.primitives[0].indices, c.triangles);
        EXPECT_TRUE(m.warnings.empty());
    }
    // Each triangulated strip triangle has the first one's orientation (+z here).
    test::SkinnedTriangle strip = five;
    strip.mode = 5;
    const Model sm = load(strip, "strip.gltf");
    const auto& p = sm.primitives[0];
    for (std::size_t t = 0; t < p.indices.size(); t += 3) {
        const glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]],
                        d = p.positions[p.indices[t + 2]];
        EXPECT_GT(glm::cross(b - a, d - a).z, 0.0f) << "triangle " << t / 3;
    }
    test::SkinnedTriangle lines = five;
    lines.mode = 1;
    const Model lm = load(lines, "lines.gltf");
    EXPECT_TRUE(lm.primitives[0].indices.empty());
    ASSERT_EQ(lm.warnings.size(), 1u);
    EXPECT_NE(lm.warnings[0].find("without faces"), std::string::npos) << lm.warnings[0];
    test::SkinnedTriangle bad = five;
    bad.mode = 5;
    bad.indices = {0, 1, 5};
    test::writeBytes(dir + "/bad.gltf", bad.build().gltf());
    auto refused = gltf::load(dir + "/bad.gltf");
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, Errc::index_out_of_range);
    EXPECT_NE(refused.error().message.find("index 5"), std::string::npos)
        << refused.error().message;
}

TEST(gltf_load, MorphWeightChannelsAreReportedAsUnsupported) {
    auto g = test::SkinnedTriangle{}.build();
    g.json["animations"][0]["channels"].push_back(
        {{"sampler", 0}, {"target", {{"node", 2}, {"path", "weights"}}}});
    const std::string path = test::tempDir("vqm_gltf") + "/weights.gltf";
    test::writeBytes(path, g.gltf());
    const Model m = loadOrFail(path);
    ASSERT_EQ(m.animations[0].channels.size(), 1u);
    bool warned = false;
    for (const auto& w : m.warnings) warned |= w.find("morph target weights") != std::string::npos;
    EXPECT_TRUE(warned);
}

}  // namespace
