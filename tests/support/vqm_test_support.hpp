// Shared test helpers: named tolerances, seeded random inputs, and an independent
// double-precision 4x4 matrix oracle. Tests only; never installed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "vqm/vqm.hpp"

namespace vqm::test {

// Relative to max(1, |reference|). MATH.md 3.9: the largest errors seen were 1e-13 (double) and
// 6.5e-5 (float, coordinates up to about 50). Double: a compose, inverse or apply is a few dozen
// roundings of terms of the size of the result, then chains of up to a few of them: some hundred
// eps = 2.2e-14 each; the largest measured over the double tests (test_vqm, test_paper,
// test_jobs) is 4.8e-14 (Vqm/double.InverseBothSides), so 2e-13 is 4x that.
inline constexpr double kDoubleTol = 2e-13;
inline constexpr float kFloatTol = 2e-4f;

template <typename T>
constexpr T tolerance() {
    if constexpr (sizeof(T) == sizeof(double))
        return T(kDoubleTol);
    else
        return T(kFloatTol);
}

inline double relErr(double got, double want) {
    return std::abs(got - want) / std::max(1.0, std::abs(want));
}

template <typename T>
double maxRelErr(const Vec3<T>& got, const Vec3<double>& want) {
    return std::max({relErr(double(got.x), want.x), relErr(double(got.y), want.y),
                     relErr(double(got.z), want.z)});
}

// Fixed-seed generator for property tests.
class Random {
  public:
    explicit Random(std::uint64_t seed) : gen_(seed) {}

    double uniform(double lo, double hi) {
        return std::uniform_real_distribution<double>(lo, hi)(gen_);
    }
    int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(gen_); }
    Vec3<double> vec(double lo, double hi) {
        return {uniform(lo, hi), uniform(lo, hi), uniform(lo, hi)};
    }

    // A uniformly random unit quaternion (normalised Gaussian 4-vector).
    Quat<double> unitQuat() {
        std::normal_distribution<double> n(0.0, 1.0);
        while (true) {
            const Quat<double> q = quatWXYZ(n(gen_), n(gen_), n(gen_), n(gen_));
            if (glm::length(q) > 1e-3) return glm::normalize(q);
        }
    }
    // Diagonal scale in [lo, hi] per axis.
    Mat3<double> diagonalScale(double lo = 0.25, double hi = 3.0) {
        return diagonal(Vec3<double>(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi)));
    }
    // General 3x3 with entries in [-2, 2] and |det| > 0.5 (about half negative).
    Mat3<double> generalMatrix() {
        while (true) {
            Mat3<double> m;
            for (int c = 0; c < 3; ++c)
                for (int r = 0; r < 3; ++r) m[c][r] = uniform(-2.0, 2.0);
            if (std::abs(glm::determinant(m)) > 0.5) return m;
        }
    }
    VQMd vqm(bool generalM) {
        return VQMd(vec(-5.0, 5.0), unitQuat(), generalM ? generalMatrix() : diagonalScale());
    }

    std::mt19937_64& engine() { return gen_; }

  private:
    std::mt19937_64 gen_;
};

// A random forest of n joints (each non-first joint a root with probability rootChance, else a
// child of an earlier joint), then relabelled by a random permutation so that parents may come
// after their children.
inline std::vector<std::int32_t> randomForest(Random& rng, int n, double rootChance = 0.1) {
    std::vector<std::int32_t> topo(n);
    for (int k = 0; k < n; ++k)
        topo[k] = (k == 0 || rng.uniform(0, 1) < rootChance) ? -1 : rng.integer(0, k - 1);
    std::vector<std::int32_t> perm(n);
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng.engine());
    std::vector<std::int32_t> parents(n);
    for (int k = 0; k < n; ++k) parents[perm[k]] = topo[k] < 0 ? -1 : perm[topo[k]];
    return parents;
}

// Typed tests over both precisions, named /float and /double.
struct ScalarNames {
    template <typename T>
    static std::string GetName(int) {
        return std::is_same_v<T, float> ? "float" : "double";
    }
};
using Scalars = ::testing::Types<float, double>;

// Declares the typed test suite `Name` over Scalars: TYPED_TEST(Name, ...) then runs once in
// float (Name/float) and once in double (Name/double), with TypeParam the scalar.
#define VQM_SCALAR_TEST_SUITE(Name)         \
    template <typename T>                   \
    class Name : public ::testing::Test {}; \
    TYPED_TEST_SUITE(Name, ::vqm::test::Scalars, ::vqm::test::ScalarNames)

// t in double with its exact float values: Unchecked, so q is not renormalised in double.
template <typename T>
VQMd toDouble(const BasicVQM<T>& t) {
    return VQMd(VQMd::Unchecked{}, Vec3<double>(t.v()), Quat<double>(t.q()), Mat3<double>(t.M()));
}

// The oracle: the affine 4x4 of [v, q, M] built from GLM's own matrix functions,
// translate(v) * mat4_cast(q) * mat4(M), independent of vqm::toMatrix().
inline glm::dmat4 oracleMatrix(const Vec3<double>& v, const Quat<double>& q,
                               const Mat3<double>& M) {
    return glm::translate(glm::dmat4(1.0), v) * glm::mat4_cast(glm::normalize(q)) * glm::dmat4(M);
}
inline glm::dmat4 oracleMatrix(const VQMd& t) {
    return oracleMatrix(t.v(), t.q(), t.M());
}

inline Vec3<double> applyMatrix(const glm::dmat4& m, const Vec3<double>& p) {
    return Vec3<double>(m * glm::dvec4(p, 1.0));
}

inline double maxAbsDiff(const glm::dmat4& a, const glm::dmat4& b) {
    double e = 0.0;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) e = std::max(e, std::abs(a[c][r] - b[c][r]));
    return e;
}

}  // namespace vqm::test
