// Tests for paper.hpp: the tutorial's quaternion-matrix algebra (Zaldivar 2016), what holds and
// what does not (MATH.md 3.3, 4, errata E6, E7, E8, E12).
//
// DO NOT "FIX" vqm::compose() TO MATCH THE PAPER. The tutorial's concatenation formula (2) stores
// the whole linear part R2 M2 R1 M1 as M, and formula (1) then rotates by q2 q1 a second time.
// The tests below show it on MATH.md test vector 1 ((-1,0,0) instead of (0,1,0)), on vector 3,
// on random inputs, and by its lack of associativity. compose() implements the exact law
// M = R1^T M2 R1 M1 (MATH.md 3.5), whose paper-notation form is correctLawInPaperNotation().
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include <gtest/gtest.h>

#include "vqm/paper.hpp"
#include "vqm/vqm.hpp"
#include "vqm_property_test_support.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

using paper::Triple;

constexpr int kCases = 4000;

template <typename T, int C, int R>
double matErr(const glm::mat<C, R, T, glm::defaultp>& got,
              const glm::mat<C, R, T, glm::defaultp>& want) {
    double e = 0.0;
    for (int c = 0; c < C; ++c)
        for (int r = 0; r < R; ++r) e = std::max(e, relErr(double(got[c][r]), double(want[c][r])));
    return std::isnan(e) ? std::numeric_limits<double>::infinity() : e;
}
template <typename T>
double vecErr(const Vec3<T>& got, const Vec3<T>& want) {
    return maxRelErr(got, Vec3<double>(want));
}
template <typename T>
double vec4Err(const Vec4<T>& got, const Vec4<T>& want) {
    double e = 0.0;
    for (int i = 0; i < 4; ++i) e = std::max(e, relErr(double(got[i]), double(want[i])));
    return e;
}

// A quaternion of random length in [0.5, 2]: the quaternion-matrix rules do not need unit q.
template <typename T>
Quat<T> anyQuat(Random& rng) {
    return Quat<T>(rng.unitQuat() * rng.uniform(0.5, 2.0));
}
template <typename T>
Mat4<T> anyMat4(Random& rng) {
    Mat4<T> m;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) m[c][r] = T(rng.uniform(-2, 2));
    return m;
}
template <typename T>
Mat4<T> blockdiag(const Mat3<T>& R) {
    return Mat4<T>(R);
}

VQM_SCALAR_TEST_SUITE(Paper);

// ---------------------------------------------------------------------------------------------
// The properties the paper lists (MATH.md 3.3): all true.

TYPED_TEST(Paper, QuaternionMatrixAssociativityRules) {
    using T = TypeParam;
    using paper::mul;
    Random rng(101);
    Worst a, b, c, e;
    const Quat<T> one(T(1), T(0), T(0), T(0));
    for (int i = 0; i < kCases; ++i) {
        const Quat<T> q1 = anyQuat<T>(rng), q2 = anyQuat<T>(rng);
        const Mat4<T> M = anyMat4<T>(rng);
        a.add(matErr(mul(q1, mul(M, q2)), mul(mul(q1, M), q2)), i);  // q1.(M.q2) = (q1.M).q2
        b.add(matErr(mul(q1, mul(q2, M)), mul(q1 * q2, M)), i);      // q1.(q2.M) = (q1 q2).M
        c.add(matErr(mul(mul(M, q1), q2), mul(M, q1 * q2)), i);      // (M.q1).q2 = M.(q1 q2)
        e.add(std::max(matErr(mul(one, M), M), matErr(mul(M, one), M)), i);  // e.M = M = M.e
    }
    EXPECT_LT(a.err, tolerance<T>()) << "q1.(M.q2), case " << a.index;
    EXPECT_LT(b.err, tolerance<T>()) << "q1.(q2.M), case " << b.index;
    EXPECT_LT(c.err, tolerance<T>()) << "(M.q1).q2, case " << c.index;
    EXPECT_EQ(e.err, 0.0) << "identity, case " << e.index;
}

TYPED_TEST(Paper, RotatingMThenRIsRotatingTheResult) {
    // q (M r) q^-1 = (q.M.q^-1) r for a general 4x4 M and a 4-vector r read as a quaternion.
    using T = TypeParam;
    Random rng(102);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const Quat<T> q = anyQuat<T>(rng);
        const Mat4<T> M = anyMat4<T>(rng);
        const Vec4<T> r(Vec4<double>(rng.vec(-5, 5), rng.uniform(-5, 5)));
        const Vec4<T> left = paper::quatAsColumn(q * paper::columnAsQuat(M * r) * glm::inverse(q));
        const Vec4<T> right = paper::conjugate(q, M) * r;
        w.add(vec4Err(left, right), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Paper, ProductOfConjugates) {
    // (q2.N.q2^-1)(q1.M.q1^-1) = q2.(N (q1.M.q1^-1)).q2^-1
    using T = TypeParam;
    Random rng(103);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const Quat<T> q1 = anyQuat<T>(rng), q2 = anyQuat<T>(rng);
        const Mat4<T> M = anyMat4<T>(rng), N = anyMat4<T>(rng);
        const Mat4<T> left = paper::conjugate(q2, N) * paper::conjugate(q1, M);
        const Mat4<T> right = paper::conjugate(q2, N * paper::conjugate(q1, M));
        w.add(matErr(left, right), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Paper, ConjugationIsLeftRotationNotSimilarity) {
    // q.M.q^-1 = blockdiag(R, 1) M and q^-1.M.q = blockdiag(R^T, 1) M: each column rotated, NOT
    // R M R^T (MATH.md 0.4, erratum E6). This is why formula (2) rotates twice.
    using T = TypeParam;
    Random rng(104);
    Worst left, leftInverse;
    double similarity = 0.0;
    for (int i = 0; i < kCases; ++i) {
        const Quat<T> q = anyQuat<T>(rng);
        const Mat3<T> R = glm::mat3_cast(glm::normalize(q));
        const Mat4<T> M = anyMat4<T>(rng);
        left.add(matErr(paper::conjugate(q, M), blockdiag(R) * M), i);
        leftInverse.add(
            matErr(paper::conjugate(glm::inverse(q), M), blockdiag(glm::transpose(R)) * M), i);
        const Mat3<T> M3(M);
        const Mat3<T> conj3(paper::conjugate(q, paper::homogeneous(M3)));
        similarity = std::max(similarity, matErr(conj3, R * M3 * glm::transpose(R)));
    }
    EXPECT_LT(left.err, tolerance<T>()) << "case " << left.index;
    EXPECT_LT(leftInverse.err, tolerance<T>()) << "case " << leftInverse.index;
    EXPECT_GT(similarity, 1.0);
}

TYPED_TEST(Paper, HomogeneousFormAndApply) {
    // blockdiag(M, 1) in the (x, y, z, s) layout, and formula (1) on raw triples.
    using T = TypeParam;
    Random rng(105);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, true);
        const Mat4<T> H = paper::homogeneous(t.M());
        ASSERT_EQ(Mat3<T>(H), t.M());
        ASSERT_EQ(H[3], Vec4<T>(T(0), T(0), T(0), T(1)));
        ASSERT_EQ(H[0][3], T(0));
        const Vec3<T> r(rng.vec(-5, 5));
        w.add(vecErr(paper::apply(paper::triple(t), r), t * r), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
    // The column <-> quaternion reading is (x, y, z, s): s is the scalar w.
    const Quat<T> q = paper::columnAsQuat(Vec4<T>(T(1), T(2), T(3), T(4)));
    EXPECT_EQ(q.w, T(4));
    EXPECT_EQ(q.x, T(1));
    EXPECT_EQ(q.y, T(2));
    EXPECT_EQ(q.z, T(3));
    EXPECT_EQ(paper::quatAsColumn(q), Vec4<T>(T(1), T(2), T(3), T(4)));
}

// ---------------------------------------------------------------------------------------------
// The vector-space operations (erratum E12).

TYPED_TEST(Paper, AdditionIsNotASumOfTransforms) {
    using T = TypeParam;
    Random rng(106);
    double worst = 0.0;
    int wrong = 0;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> a = randomVQM<T>(rng, i % 2 == 1), b = randomVQM<T>(rng, i % 2 == 1);
        const Vec3<T> r(rng.vec(-5, 5));
        const Triple<T> sum = paper::triple(a) + paper::triple(b);
        ASSERT_EQ(sum.v, a.v() + b.v());
        ASSERT_EQ(sum.M, a.M() + b.M());
        if (glm::length(sum.q) < T(1e-3)) continue;  // q1 + q2 = 0 is no rotation at all
        const double e = vecErr(paper::apply(sum, r), a * r + b * r);
        worst = std::max(worst, e);
        if (e > 0.01) ++wrong;
    }
    EXPECT_GT(worst, 10.0);  // MATH.md 4: up to 72
    EXPECT_GT(wrong, kCases * 9 / 10);
}

TYPED_TEST(Paper, ScalarMultipleIsAScaledTransform) {
    // (cT)(r) = c T(r) for c != 0: cq is the same rotation, and cM, cv scale the rest.
    using T = TypeParam;
    Random rng(107);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, i % 2 == 1);
        double c = rng.uniform(-3, 3);
        if (std::abs(c) < 0.1) c = 0.5;
        const Vec3<T> r(rng.vec(-5, 5));
        const Triple<T> scaled = T(c) * paper::triple(t);
        ASSERT_EQ(scaled.q, T(c) * t.q());
        w.add(vecErr(paper::apply(scaled, r), T(c) * (t * r)), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

// ---------------------------------------------------------------------------------------------
// The correct law in the paper's notation (MATH.md 3.5, as RTM transcribes Aristidou & Li).

TYPED_TEST(Paper, CorrectLawInPaperNotationIsCompose) {
    using T = TypeParam;
    Random rng(108);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> parent = randomVQM<T>(rng, i % 2 == 1),
                          child = randomVQM<T>(rng, i % 2 == 1);
        w.add(matErr(paper::correctLawInPaperNotation(parent, child), compose(parent, child).M()),
              i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

// ---------------------------------------------------------------------------------------------
// Formula (2) is NOT the composition (erratum E8). Keep these tests: they are the reason
// compose() differs from the paper.

template <typename T>
BasicVQM<T> asVQM(const Triple<T>& t) {
    return BasicVQM<T>::make(t.v, t.q, t.M).value();
}

TYPED_TEST(Paper, Formula2FailsTestVector1) {
    // MATH.md 8.1: T2 = [0, Rz(90), I], T1 = identity, r = (1,0,0). Even with M = I.
    using T = TypeParam;
    const BasicVQM<T> t2(Vec3<T>(T(0)), rotZ<T>(90), Mat3<T>(T(1)));
    const BasicVQM<T> t1;
    const Vec3<T> r(T(1), T(0), T(0));
    const Vec3<T> wrong = paper::apply(paper::formula2(t2, t1), r);
    EXPECT_NEAR(double(wrong.x), -1.0, 1e-6);
    EXPECT_NEAR(double(wrong.y), 0.0, 1e-6);
    EXPECT_NEAR(double(wrong.z), 0.0, 1e-6);
    const Vec3<T> right = compose(t2, t1) * r;
    EXPECT_NEAR(double(right.x), 0.0, 1e-6);
    EXPECT_NEAR(double(right.y), 1.0, 1e-6);
    EXPECT_NEAR(double(right.z), 0.0, 1e-6);
}

TYPED_TEST(Paper, Formula2FailsTestVector3) {
    // MATH.md 8.3: (P o C)(1,1,1) = (0,-3,9); formula (2) gives (4,-4,4).
    using T = TypeParam;
    const BasicVQM<T> parent(Vec3<T>(T(0), T(0), T(5)), rotX<T>(90),
                             diagonal(Vec3<T>(T(1), T(2), T(3))));
    const BasicVQM<T> child(Vec3<T>(T(1), T(0), T(0)), rotZ<T>(90),
                            diagonal(Vec3<T>(T(2), T(1), T(1))));
    const Vec3<T> r(T(1));
    const Vec3<T> wrong = paper::apply(paper::formula2(parent, child), r);
    EXPECT_NEAR(double(wrong.x), 4.0, 1e-5);
    EXPECT_NEAR(double(wrong.y), -4.0, 1e-5);
    EXPECT_NEAR(double(wrong.z), 4.0, 1e-5);
    const Vec3<T> right = compose(parent, child) * r;
    EXPECT_NEAR(double(right.x), 0.0, 1e-5);
    EXPECT_NEAR(double(right.y), -3.0, 1e-5);
    EXPECT_NEAR(double(right.z), 9.0, 1e-5);
}

TYPED_TEST(Paper, Formula2FailsOnRandomInputs) {
    using T = TypeParam;
    Random rng(109);
    Worst whole, fixed;
    double worst = 0.0;
    int wrong = 0;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t2 = randomVQM<T>(rng, i % 2 == 1), t1 = randomVQM<T>(rng, i % 2 == 1);
        const Vec3<T> r(rng.vec(-5, 5));
        const Triple<T> f = paper::formula2(t2, t1);
        const Vec3<T> want = t2 * (t1 * r);
        const double e = vecErr(paper::apply(f, r), want);
        worst = std::max(worst, e);
        if (e > 0.01) ++wrong;
        // What Ms really is: the whole linear part R2 M2 R1 M1, so Ms r + T2(v1) is right ...
        whole.add(vecErr(f.M * r + f.v, want), i);
        // ... and (q2 q1)^-1 . Ms . (q2 q1) is the correct M.
        const Quat<T> q = f.q;
        const Mat3<T> M(paper::mul(paper::mul(glm::inverse(q), paper::homogeneous(f.M)), q));
        fixed.add(matErr(M, compose(t2, t1).M()), i);
        // The translation and quaternion parts are right.
        ASSERT_LT(vecErr(f.v, compose(t2, t1).v()), tolerance<T>()) << i;
    }
    EXPECT_GT(worst, 5.0);  // MATH.md 4: relative error up to 31
    EXPECT_GT(wrong, kCases * 9 / 10);
    EXPECT_LT(whole.err, tolerance<T>()) << "case " << whole.index;
    EXPECT_LT(fixed.err, tolerance<T>()) << "case " << fixed.index;
}

TYPED_TEST(Paper, Formula2IsNotAssociativeNorVQS) {
    using T = TypeParam;
    Random rng(110);
    double worst = 0.0;
    for (int i = 0; i < 1000; ++i) {
        const BasicVQM<T> a = randomVQM<T>(rng, false), b = randomVQM<T>(rng, false),
                          c = randomVQM<T>(rng, false);
        const BasicVQM<T> left = asVQM(paper::formula2(asVQM(paper::formula2(c, b)), a));
        const BasicVQM<T> right = asVQM(paper::formula2(c, asVQM(paper::formula2(b, a))));
        worst = std::max(worst, matErr(left.M(), right.M()));
        // The correct law is associative on the same inputs.
        ASSERT_LT(matErr(compose(compose(c, b), a).M(), compose(c, compose(b, a)).M()),
                  tolerance<T>())
            << i;
    }
    EXPECT_GT(worst, 5.0);  // MATH.md 4: up to 43.8
    // Nor does it reduce to the VQS rule [T2 v1, q2 q1, s2 s1] for uniform scale.
    const BasicVQM<T> t2 = BasicVQM<T>::fromVQS(Vec3<T>(T(0)), rotZ<T>(90), T(2)).value();
    const BasicVQM<T> t1 = BasicVQM<T>::fromVQS(Vec3<T>(T(0)), rotX<T>(90), T(3)).value();
    EXPECT_GT(matErr(paper::formula2(t2, t1).M, Mat3<T>(T(6))), 1.0);
    EXPECT_LT(matErr(compose(t2, t1).M(), Mat3<T>(T(6))), tolerance<T>());
}

// ---------------------------------------------------------------------------------------------
// "Multiplication on T" is wrong too (erratum E7): its M is R1^T M2 R1^T M1.

TYPED_TEST(Paper, MultiplicationOnTIsWrong) {
    using T = TypeParam;
    Random rng(111);
    Worst form, vq;
    double worst = 0.0;
    int wrong = 0;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t1 = randomVQM<T>(rng, i % 2 == 1), t2 = randomVQM<T>(rng, i % 2 == 1);
        const Vec3<T> r(rng.vec(-5, 5));
        const Triple<T> m = paper::multiplicationOnT(t1, t2);  // "apply T1, then T2"
        const double e = vecErr(paper::apply(m, r), t2 * (t1 * r));
        worst = std::max(worst, e);
        if (e > 0.01) ++wrong;
        const Mat3<T> R1 = glm::mat3_cast(t1.q());
        form.add(matErr(m.M, glm::transpose(R1) * t2.M() * glm::transpose(R1) * t1.M()), i);
        const BasicVQM<T> right = compose(t2, t1);
        vq.add(std::max(vecErr(m.v, right.v()), vec4Err(paper::quatAsColumn(glm::normalize(m.q)),
                                                        paper::quatAsColumn(right.q()))),
               i);
    }
    EXPECT_GT(worst, 5.0);  // MATH.md 4: up to 34.4
    EXPECT_GT(wrong, kCases * 9 / 10);
    EXPECT_LT(form.err, tolerance<T>()) << "case " << form.index;
    EXPECT_LT(vq.err, tolerance<T>()) << "translation and quaternion parts, case " << vq.index;
}

}  // namespace
}  // namespace vqm::test
