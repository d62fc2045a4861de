// Tests for blending.hpp: BlendingJob against the blend written out in double by components (sign
// flips to the first weighted layer's hemisphere, weights over their sum), one layer reproducing
// its locals, all weights zero giving the rest pose, q and -q blending as one rotation, weights
// that only scale together changing nothing, and every refusal of validate() (output untouched).
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/blending.hpp"
#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

VQM_SCALAR_TEST_SUITE(Blending);

// A random local with a rotation of either sign and a diagonal scale, in T.
template <typename T>
BasicVQM<T> randomLocal(Random& rng) {
    Quat<double> q = rng.unitQuat();
    if (rng.uniform(0, 1) < 0.5) q = -q;
    return VQMd(VQMd::Unchecked{}, rng.vec(-3, 3), q, rng.diagonalScale(0.5, 2.0)).cast<T>();
}

// `layers` layers of nodes x instances random locals and weights in [0, 2] (some exactly 0).
template <typename T>
struct Layers {
    std::vector<std::vector<BasicVQM<T>>> locals;
    std::vector<std::vector<T>> weights;
    std::vector<BlendLayer<T>> views;
    std::vector<BasicVQM<T>> rest;

    Layers(Random& rng, std::size_t layers, std::size_t nodes, std::size_t instances)
        : locals(layers), weights(layers) {
        for (std::size_t l = 0; l < layers; ++l) {
            for (std::size_t e = 0; e < nodes * instances; ++e)
                locals[l].push_back(randomLocal<T>(rng));
            for (std::size_t i = 0; i < instances; ++i)
                weights[l].push_back(rng.uniform(0, 1) < 0.2 ? T(0) : T(rng.uniform(0, 2)));
        }
        for (std::size_t n = 0; n < nodes; ++n) rest.push_back(randomLocal<T>(rng));
        refreshViews();
    }
    // The views again, after a test changed (a copy of) the arrays.
    void refreshViews() {
        views.clear();
        for (std::size_t l = 0; l < locals.size(); ++l) views.push_back({locals[l], weights[l]});
    }
};

template <typename T>
BlendingJob<T> jobFor(const Layers<T>& L, std::size_t nodes, std::size_t instances,
                      std::vector<BasicVQM<T>>& out) {
    out.assign(nodes * instances, BasicVQM<T>());
    BlendingJob<T> job;
    job.nodes = nodes;
    job.instances = instances;
    job.layers = L.views;
    job.rest = L.rest;
    job.output = out;
    return job;
}

// The blend of node `at` of instance i in double, component by component.
VQMd oracleBlend(const std::vector<VQMd>& ts, const std::vector<double>& ws, const VQMd& rest) {
    double total = 0;
    for (double w : ws) total += w;
    if (total == 0) return rest;
    std::size_t first = 0;
    while (ws[first] == 0) ++first;
    const Quat<double> pivot = ts[first].q();
    double v[3] = {0, 0, 0}, q[4] = {0, 0, 0, 0}, M[3][3] = {};
    for (std::size_t l = 0; l < ts.size(); ++l) {
        const Quat<double> ql = ts[l].q();
        const double dot = ql.w * pivot.w + ql.x * pivot.x + ql.y * pivot.y + ql.z * pivot.z;
        const double s = dot < 0 ? -ws[l] : ws[l];
        const double qc[4] = {ql.w, ql.x, ql.y, ql.z};
        for (int c = 0; c < 4; ++c) q[c] += s * qc[c];
        for (int r = 0; r < 3; ++r) {
            v[r] += ws[l] * ts[l].v()[r];
            for (int c = 0; c < 3; ++c) M[c][r] += ws[l] * ts[l].M()[c][r];
        }
    }
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    Mat3<double> m;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) m[c][r] = M[c][r] / total;
    return VQMd(VQMd::Unchecked{}, Vec3<double>(v[0], v[1], v[2]) / total,
                Quat<double>(q[0] / n, q[1] / n, q[2] / n, q[3] / n), m);
}

// The largest difference of v, q and M entries (q up to sign), relative to max(1, |entry|).
double difference(const VQMd& a, const VQMd& b) {
    double e = 0;
    const auto d = [&](double x, double y) {
        e = std::max(e, std::abs(x - y) / std::max(1.0, std::abs(y)));
    };
    for (int r = 0; r < 3; ++r) {
        d(a.v()[r], b.v()[r]);
        for (int c = 0; c < 3; ++c) d(a.M()[c][r], b.M()[c][r]);
    }
    const double sign = glm::dot(a.q(), b.q()) < 0 ? -1 : 1;
    for (int c = 0; c < 4; ++c) d(sign * a.q()[c], b.q()[c]);
    return e;
}

// Every transform of `out` within 4 eps of T of the same one of `expected` (q up to sign).
template <typename T>
void expectWithinFourEps(const std::vector<BasicVQM<T>>& out,
                         const std::vector<BasicVQM<T>>& expected) {
    ASSERT_LE(out.size(), expected.size());
    for (std::size_t e = 0; e < out.size(); ++e)
        EXPECT_LE(difference(toDouble(out[e]), toDouble(expected[e])),
                  4 * std::numeric_limits<T>::epsilon())
            << "transform " << e;
}

// 1 to 4 layers, 7 nodes, 9 instances. The blend rounds a sum of at most 4 products and one
// division in T: the bound is 16 eps of T; measured about 4 eps.
TYPED_TEST(Blending, MatchesTheBlendWrittenOutInDouble) {
    using T = TypeParam;
    Random rng(41);
    const std::size_t nodes = 7, instances = 9;
    const double tol = 16 * std::numeric_limits<T>::epsilon();
    for (std::size_t layers = 1; layers <= kMaxBlendLayers; ++layers) {
        const Layers<T> L(rng, layers, nodes, instances);
        std::vector<BasicVQM<T>> out;
        const Status st = jobFor(L, nodes, instances, out).run();
        ASSERT_TRUE(st) << st.error().message;
        for (std::size_t i = 0; i < instances; ++i)
            for (std::size_t n = 0; n < nodes; ++n) {
                std::vector<VQMd> ts;
                std::vector<double> ws;
                for (std::size_t l = 0; l < layers; ++l) {
                    ts.push_back(toDouble(L.locals[l][i * nodes + n]));
                    ws.push_back(double(L.weights[l][i]));
                }
                const VQMd expected = oracleBlend(ts, ws, toDouble(L.rest[n]));
                EXPECT_LE(difference(toDouble(out[i * nodes + n]), expected), tol)
                    << layers << " layers, instance " << i << " node " << n;
            }
    }
}

TYPED_TEST(Blending, OneLayerReproducesItsLocals) {
    using T = TypeParam;
    Random rng(42);
    Layers<T> L(rng, 1, 5, 3);
    L.weights[0] = {T(1), T(0.37), T(5)};
    L.refreshViews();
    std::vector<BasicVQM<T>> out;
    ASSERT_TRUE(jobFor(L, 5, 3, out).run());
    expectWithinFourEps(out, L.locals[0]);
}

TYPED_TEST(Blending, AllWeightsZeroGiveTheRestPose) {
    using T = TypeParam;
    Random rng(43);
    Layers<T> L(rng, 3, 4, 2);
    for (auto& w : L.weights) w = {T(0), T(0.5)};
    L.refreshViews();
    std::vector<BasicVQM<T>> out;
    ASSERT_TRUE(jobFor(L, 4, 2, out).run());
    for (std::size_t n = 0; n < 4; ++n) {
        EXPECT_EQ(out[n].v(), L.rest[n].v());
        EXPECT_EQ(out[n].q(), L.rest[n].q());
        EXPECT_EQ(out[n].M(), L.rest[n].M());
        EXPECT_GT(difference(toDouble(out[4 + n]), toDouble(L.rest[n])), 1e-3);  // instance 1
    }
}

// The same rotation as q and as -q in two layers: aligned, they blend to that rotation; summed
// without the flip they would cancel to zero.
TYPED_TEST(Blending, QAndMinusQBlendAsOneRotation) {
    using T = TypeParam;
    Random rng(44);
    Layers<T> L(rng, 2, 3, 1);
    for (std::size_t n = 0; n < 3; ++n) {
        const BasicVQM<T>& a = L.locals[0][n];
        L.locals[1][n] = BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, a.v(), -a.q(), a.M());
    }
    L.weights = {{T(1)}, {T(1)}};
    L.refreshViews();
    std::vector<BasicVQM<T>> out;
    ASSERT_TRUE(jobFor(L, 3, 1, out).run());
    expectWithinFourEps(out, L.locals[0]);
}

TYPED_TEST(Blending, WeightsScaledTogetherChangeNothing) {
    using T = TypeParam;
    Random rng(45);
    Layers<T> L(rng, 3, 6, 4);
    std::vector<BasicVQM<T>> a, b;
    ASSERT_TRUE(jobFor(L, 6, 4, a).run());
    for (auto& ws : L.weights)
        for (T& w : ws) w *= T(8);  // a power of two: the scaled weights are exact
    ASSERT_TRUE(jobFor(L, 6, 4, b).run());
    expectWithinFourEps(b, a);
}

TYPED_TEST(Blending, ValidateRefusesEveryBadInput) {
    using T = TypeParam;
    Random rng(46);
    const std::size_t nodes = 3, instances = 2;
    const auto refused = [&](BlendingJob<T> job, Errc code, const char* says) {
        const std::vector<BasicVQM<T>> before(job.output.begin(), job.output.end());
        const Status st = job.run();
        ASSERT_FALSE(st);
        EXPECT_EQ(st.error().code, code) << st.error().message;
        EXPECT_NE(st.error().message.find(says), std::string::npos) << st.error().message;
        for (std::size_t e = 0; e < before.size(); ++e)
            EXPECT_EQ(job.output[e].v(), before[e].v()) << "a refused job wrote its output";
    };
    Layers<T> five(rng, 5, nodes, instances);
    std::vector<BasicVQM<T>> out;
    refused(jobFor(five, nodes, instances, out), Errc::invalid_argument, "1 to 4");
    Layers<T> L(rng, 2, nodes, instances);
    {
        auto job = jobFor(L, nodes, instances, out);
        job.layers = {};
        refused(job, Errc::invalid_argument, "0 blend layers");
    }
    {
        Layers<T> bad = L;
        bad.locals[1].pop_back();
        bad.refreshViews();
        refused(jobFor(bad, nodes, instances, out), Errc::size_mismatch, "blend layer 1");
    }
    {
        Layers<T> bad = L;
        bad.weights[0] = {T(1)};
        bad.refreshViews();
        refused(jobFor(bad, nodes, instances, out), Errc::size_mismatch, "weights");
    }
    for (const T w :
         {T(-0.5), std::numeric_limits<T>::quiet_NaN(), std::numeric_limits<T>::infinity()}) {
        Layers<T> bad = L;
        bad.weights[1][1] = w;
        bad.refreshViews();
        refused(jobFor(bad, nodes, instances, out), Errc::invalid_argument, "instance 1");
    }
    {
        auto job = jobFor(L, nodes, instances, out);
        job.rest = job.rest.first(2);
        refused(job, Errc::size_mismatch, "rest pose");
    }
    {
        auto job = jobFor(L, nodes, instances, out);
        job.output = job.output.first(5);
        refused(job, Errc::size_mismatch, "output");
    }
    {
        std::vector<BasicVQM<T>> inPlace = L.locals[0];
        std::vector<BlendLayer<T>> views = {{inPlace, L.weights[0]}, L.views[1]};
        auto job = jobFor(L, nodes, instances, out);
        job.layers = views;
        job.output = inPlace;
        refused(job, Errc::invalid_argument, "overlaps");
    }
}

}  // namespace
}  // namespace vqm::test
