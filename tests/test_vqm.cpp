// Tests for vqm.hpp: formula (1), the group law, matrices and polar decomposition, canonical
// form, normals, interpolation and every error path. The reference is the independent double
// 4x4 oracle of vqm_test_support.hpp (translate * mat4_cast * mat4(M)); section numbers are
// those of MATH.md. Property tests run on fixed seeds, in float and double.
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include <gtest/gtest.h>

#include "vqm/vqm.hpp"
#include "vqm_property_test_support.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

constexpr int kCases = 4000;

// ---------------------------------------------------------------------------------------------
// Helpers.

// Largest entry-wise error relative to max(1, |want|) (MATH.md 4).
template <typename T, int N>
double matErr(const glm::mat<N, N, T, glm::defaultp>& got,
              const glm::mat<N, N, double, glm::defaultp>& want) {
    double e = 0.0;
    for (int c = 0; c < N; ++c)
        for (int r = 0; r < N; ++r) e = std::max(e, relErr(double(got[c][r]), want[c][r]));
    return std::isnan(e) ? std::numeric_limits<double>::infinity() : e;
}
template <typename T>
double quatErr(const Quat<T>& got, const Quat<double>& want) {
    return std::max({relErr(double(got.w), want.w), relErr(double(got.x), want.x),
                     relErr(double(got.y), want.y), relErr(double(got.z), want.z)});
}
// q and -q are the same rotation.
template <typename T>
double quatErrUpToSign(const Quat<T>& got, const Quat<double>& want) {
    return std::min(quatErr(got, want), quatErr(got, -want));
}
template <typename T>
double vqmErr(const BasicVQM<T>& got, const VQMd& want) {
    return std::max(
        {maxRelErr(got.v(), want.v()), quatErr(got.q(), want.q()), matErr(got.M(), want.M())});
}

// Sylvester's criterion: a symmetric 3x3 is positive definite iff its leading minors are > 0.
bool positiveDefinite(const Mat3<double>& m) {
    const double m1 = m[0][0];
    const double m2 = m[0][0] * m[1][1] - m[1][0] * m[0][1];
    return m1 > 0.0 && m2 > 0.0 && glm::determinant(m) > 0.0;
}
double asymmetry(const Mat3<double>& m) {
    return std::max(
        {std::abs(m[0][1] - m[1][0]), std::abs(m[0][2] - m[2][0]), std::abs(m[1][2] - m[2][1])});
}

// An equivalent representation of the same transform: [v, q p, R(p)^T M] (MATH.md 3.1).
template <typename T>
BasicVQM<T> reparametrised(const BasicVQM<T>& t, const Quat<T>& p) {
    return BasicVQM<T>(t.v(), t.q() * p, glm::transpose(glm::mat3_cast(p)) * t.M());
}

VQM_SCALAR_TEST_SUITE(Vqm);

// Absolute tolerance for the section 8 vectors: exact values up to rounding of the type.
template <typename T>
constexpr double exactTol() {
    return std::is_same_v<T, float> ? 4e-6 : 1e-13;
}
// The printed six-decimal values of section 8 (e.g. 0.707107) are rounded to 5e-7.
constexpr double kPrinted = 1e-6;

template <typename T>
void expectVec(const Vec3<T>& got, double x, double y, double z, double tol) {
    EXPECT_NEAR(double(got.x), x, tol);
    EXPECT_NEAR(double(got.y), y, tol);
    EXPECT_NEAR(double(got.z), z, tol);
}
template <typename T>
void expectQuat(const Quat<T>& got, double w, double x, double y, double z, double tol) {
    EXPECT_NEAR(double(got.w), w, tol);
    EXPECT_NEAR(double(got.x), x, tol);
    EXPECT_NEAR(double(got.y), y, tol);
    EXPECT_NEAR(double(got.z), z, tol);
}
template <typename T>
void expectDiagonal(const Mat3<T>& m, double a, double b, double c, double tol) {
    const double d[3] = {a, b, c};
    for (int col = 0; col < 3; ++col)
        for (int row = 0; row < 3; ++row)
            EXPECT_NEAR(double(m[col][row]), col == row ? d[col] : 0.0, tol)
                << "M[" << col << "][" << row << "]";
}

// ---------------------------------------------------------------------------------------------
// MATH.md section 8: the fixed test vectors, exact numbers.

TYPED_TEST(Vqm, Vector1RotationComposedWithIdentity) {
    using T = TypeParam;
    const BasicVQM<T> t2(Vec3<T>(T(0)), rotZ<T>(90), Mat3<T>(T(1)));
    const BasicVQM<T> t1 = identity<T>();
    const Vec3<T> r(T(1), T(0), T(0));
    expectVec(compose(t2, t1) * r, 0, 1, 0, exactTol<T>());
    expectVec((t2 * t1) * r, 0, 1, 0, exactTol<T>());
    expectVec(t2 * (t1 * r), 0, 1, 0, exactTol<T>());
}

TYPED_TEST(Vqm, Vector2ApplyAndInverse) {
    using T = TypeParam;
    const BasicVQM<T> t(Vec3<T>(T(1), T(2), T(3)), rotZ<T>(90),
                        diagonal(Vec3<T>(T(2), T(1), T(1))));
    const Vec3<T> r(T(1));
    expectVec(t * r, 0, 4, 4, exactTol<T>());
    expectVec(transformPoint(t, r), 0, 4, 4, exactTol<T>());

    const BasicVQM<T> inv = inverse(t).value();
    expectVec(inv.v(), -1, 1, -3, exactTol<T>());
    expectQuat(inv.q(), 0.707107, 0, 0, -0.707107, kPrinted);
    expectDiagonal(inv.M(), 1, 0.5, 1, exactTol<T>());
    expectVec(inv * (t * r), 1, 1, 1, exactTol<T>());
}

TYPED_TEST(Vqm, Vector3ParentChild) {
    using T = TypeParam;
    const BasicVQM<T> parent(Vec3<T>(T(0), T(0), T(5)), rotX<T>(90),
                             diagonal(Vec3<T>(T(1), T(2), T(3))));
    const BasicVQM<T> child(Vec3<T>(T(1), T(0), T(0)), rotZ<T>(90),
                            diagonal(Vec3<T>(T(2), T(1), T(1))));
    const BasicVQM<T> pc = compose(parent, child);
    expectVec(pc.v(), 1, 0, 5, exactTol<T>());
    expectQuat(pc.q(), 0.5, 0.5, -0.5, 0.5, exactTol<T>());
    // Diagonal here only because Rz(90) permutes the axes.
    expectDiagonal(pc.M(), 4, 1, 3, exactTol<T>());

    const Vec3<T> r(T(1));
    expectVec(pc * r, 0, -3, 9, 4 * exactTol<T>());
    expectVec(parent * (child * r), 0, -3, 9, 4 * exactTol<T>());

    const Mat4<T> m = pc.toMatrix();
    const double cols[4][4] = {{0, 0, 4, 0}, {-1, 0, 0, 0}, {0, -3, 0, 0}, {1, 0, 5, 1}};
    for (int c = 0; c < 4; ++c)
        for (int row = 0; row < 4; ++row)
            EXPECT_NEAR(double(m[c][row]), cols[c][row], 4 * exactTol<T>())
                << "column " << c << " row " << row;
}

TYPED_TEST(Vqm, Vector4ShearFromRotatedNonUniformScale) {
    using T = TypeParam;
    const BasicVQM<T> parent(Vec3<T>(T(0)), Quat<T>(T(1), T(0), T(0), T(0)),
                             diagonal(Vec3<T>(T(2), T(1), T(1))));
    const BasicVQM<T> child(Vec3<T>(T(0)), rotZ<T>(45), Mat3<T>(T(1)));
    const BasicVQM<T> pc = parent * child;
    expectQuat(pc.q(), 0.923880, 0, 0, 0.382683, kPrinted);
    // Rows [[1.5,-0.5,0],[-0.5,1.5,0],[0,0,1]]; M[col][row].
    const double rows[3][3] = {{1.5, -0.5, 0}, {-0.5, 1.5, 0}, {0, 0, 1}};
    for (int row = 0; row < 3; ++row)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(double(pc.M()[c][row]), rows[row][c], exactTol<T>())
                << "row " << row << " col " << c;
    expectVec(pc * Vec3<T>(T(1), T(0), T(0)), 1.414214, 0.707107, 0, kPrinted);
    // The TRS-vec3 answer (1.414214, 1.414214, 0) is tested in test_hierarchy.
}

TYPED_TEST(Vqm, Vector5NormalUnderNonUniformScale) {
    using T = TypeParam;
    const BasicVQM<T> t(Vec3<T>(T(0)), Quat<T>(T(1), T(0), T(0), T(0)),
                        diagonal(Vec3<T>(T(2), T(1), T(1))));
    const Vec3<T> n = glm::normalize(Vec3<T>(T(1), T(-1), T(0)));
    const Vec3<T> got = transformNormal(t, n).value();
    expectVec(got, 0.447214, -0.894427, 0, kPrinted);
    const Vec3<T> tangent = transformVector(t, Vec3<T>(T(1), T(1), T(0)));
    expectVec(tangent, 2, 1, 0, exactTol<T>());
    EXPECT_NEAR(double(glm::dot(got, tangent)), 0.0, exactTol<T>());
    // The naive M n is not perpendicular.
    const Vec3<T> naive = glm::normalize(transformVector(t, n));
    expectVec(naive, 0.894427, -0.447214, 0, kPrinted);
    EXPECT_NEAR(double(glm::dot(naive, tangent)), 1.341641, kPrinted);
}

// ---------------------------------------------------------------------------------------------
// Construction, identity, factories.

TYPED_TEST(Vqm, DefaultIsExactIdentity) {
    using T = TypeParam;
    const BasicVQM<T> t;
    EXPECT_EQ(t.v(), Vec3<T>(T(0)));
    EXPECT_EQ(t.q().w, T(1));
    EXPECT_EQ(t.q().x, T(0));
    EXPECT_EQ(t.q().y, T(0));
    EXPECT_EQ(t.q().z, T(0));
    EXPECT_EQ(t.M(), Mat3<T>(T(1)));
    EXPECT_EQ(identity<T>().toMatrix(), Mat4<T>(T(1)));
    const Vec3<T> r(T(1.5), T(-2), T(3));
    EXPECT_EQ(t * r, r);
}

TYPED_TEST(Vqm, ConstructorNormalisesQuaternion) {
    using T = TypeParam;
    const BasicVQM<T> t(Vec3<T>(T(0)), quatWXYZ(T(2), T(0), T(0), T(2)), Mat3<T>(T(1)));
    expectQuat(t.q(), std::sqrt(0.5), 0, 0, std::sqrt(0.5), exactTol<T>());
    // Tiny and huge (but finite) quaternions normalise without underflow or overflow.
    const T tiny = std::numeric_limits<T>::min() * T(4);
    const T huge = std::numeric_limits<T>::max() / T(2);
    const auto a =
        BasicVQM<T>::make(Vec3<T>(T(0)), quatWXYZ(tiny, tiny, T(0), T(0)), Mat3<T>(T(1)));
    ASSERT_TRUE(a.ok());
    expectQuat(a->q(), std::sqrt(0.5), std::sqrt(0.5), 0, 0, exactTol<T>());
    const auto b =
        BasicVQM<T>::make(Vec3<T>(T(0)), quatWXYZ(huge, T(0), -huge, T(0)), Mat3<T>(T(1)));
    ASSERT_TRUE(b.ok());
    expectQuat(b->q(), std::sqrt(0.5), 0, -std::sqrt(0.5), 0, exactTol<T>());
}

TYPED_TEST(Vqm, QuatAxisAngle) {
    using T = TypeParam;
    // The axis need not be unit; the angle is in radians, right-handed.
    const Quat<T> q = quatAxisAngle(Vec3<T>(T(0), T(0), T(3)), T(kPi / 2)).value();
    expectQuat(q, std::sqrt(0.5), 0, 0, std::sqrt(0.5), exactTol<T>());
    expectVec(q * Vec3<T>(T(1), T(0), T(0)), 0, 1, 0, exactTol<T>());
    const Quat<T> zero = quatAxisAngle(Vec3<T>(T(1), T(2), T(3)), T(0)).value();
    expectQuat(zero, 1, 0, 0, 0, 0.0);

    Random rng(11);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const Vec3<double> axis = rng.vec(-3, 3);
        const double angle = rng.uniform(-2 * kPi, 2 * kPi);
        const Quat<T> got = quatAxisAngle(Vec3<T>(axis), T(angle)).value();
        const Vec3<double> u = glm::normalize(axis);
        const Quat<double> want(std::cos(angle / 2), std::sin(angle / 2) * u);
        w.add(quatErr(got, want) + std::abs(double(glm::length(got)) - 1.0), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Vqm, QuatAxisAngleWithTinyOrHugeAxis) {
    // Any non-zero finite axis names a direction: its length must not under- or overflow.
    using T = TypeParam;
    const T angle = T(kPi / 3);
    const Quat<double> want(std::cos(kPi / 6),
                            std::sin(kPi / 6) * glm::normalize(Vec3<double>(1, -2, 2)));
    for (T size : {std::numeric_limits<T>::denorm_min(), std::numeric_limits<T>::min(), T(1e-30),
                   std::numeric_limits<T>::max() / T(4)}) {
        const auto q = quatAxisAngle(Vec3<T>(size, T(-2) * size, T(2) * size), angle);
        EXPECT_TRUE(q.ok()) << double(size) << ": " << q.error().message;
        if (q.ok()) {
            EXPECT_LT(quatErr(*q, want), 16 * double(std::numeric_limits<T>::epsilon()))
                << double(size);
        }
    }
}

TYPED_TEST(Vqm, FromVQSAndFromTRS) {
    using T = TypeParam;
    Random rng(12);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const Vec3<T> v(rng.vec(-5, 5));
        const Quat<T> q(rng.unitQuat());
        const T s = T(rng.uniform(0.25, 3));
        const Vec3<T> scale(rng.vec(-3, 3));
        const BasicVQM<T> vqs = BasicVQM<T>::fromVQS(v, q, s).value();
        EXPECT_EQ(vqs.M(), Mat3<T>(s));
        EXPECT_TRUE(vqs.isVQS());
        const BasicVQM<T> trs = BasicVQM<T>::fromTRS(v, q, scale).value();
        EXPECT_EQ(trs.M(), diagonal(scale));
        const glm::dmat4 wantVqs =
            oracleMatrix(Vec3<double>(v), Quat<double>(q), glm::dmat3(double(s)));
        const glm::dmat4 wantTrs =
            oracleMatrix(Vec3<double>(v), Quat<double>(q), diagonal(Vec3<double>(scale)));
        w.add(std::max(matErr(vqs.toMatrix(), wantVqs), matErr(trs.toMatrix(), wantTrs)), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Vqm, IsVQS) {
    using T = TypeParam;
    EXPECT_TRUE(identity<T>().isVQS());
    const Quat<T> q = rotZ<T>(30);
    EXPECT_TRUE(BasicVQM<T>(Vec3<T>(T(1)), q, Mat3<T>(T(2))).isVQS());
    EXPECT_FALSE(BasicVQM<T>(Vec3<T>(T(1)), q, diagonal(Vec3<T>(T(2), T(2), T(3)))).isVQS());
    Mat3<T> shear(T(2));
    shear[1][0] = T(0.001);
    EXPECT_FALSE(BasicVQM<T>(Vec3<T>(T(1)), q, shear).isVQS());
    EXPECT_TRUE(BasicVQM<T>(Vec3<T>(T(1)), q, shear).isVQS(T(0.01)));
    EXPECT_FALSE(
        BasicVQM<T>(Vec3<T>(T(1)), q, Mat3<T>(T(-2)) * diagonal(Vec3<T>(T(1), T(1), T(-1))))
            .isVQS());
}

// ---------------------------------------------------------------------------------------------
// Formula (1), directions (MATH.md 3.2, 3.7).

TYPED_TEST(Vqm, Formula1MatchesMatrixOracle) {
    using T = TypeParam;
    Random rng(1);
    for (bool general : {false, true}) {
        Worst point, matrix;
        for (int i = 0; i < kCases; ++i) {
            const BasicVQM<T> t = randomVQM<T>(rng, general);
            const Vec3<T> r(rng.vec(-5, 5));
            const glm::dmat4 want = oracleMatrix(toDouble(t));
            const Vec3<double> p = applyMatrix(want, Vec3<double>(r));
            point.add(std::max(maxRelErr(t * r, p), maxRelErr(transformPoint(t, r), p)), i);
            matrix.add(matErr(toMatrix(t), want), i);
            ASSERT_EQ(t * r, transformPoint(t, r));
            ASSERT_EQ(t.toMatrix(), toMatrix(t));
        }
        EXPECT_LT(point.err, tolerance<T>())
            << (general ? "general" : "diagonal") << " M, case " << point.index;
        EXPECT_LT(matrix.err, tolerance<T>())
            << (general ? "general" : "diagonal") << " M, case " << matrix.index;
    }
}

TYPED_TEST(Vqm, TransformVectorHasNoTranslation) {
    using T = TypeParam;
    Random rng(2);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, true);
        const Vec3<T> d(rng.vec(-5, 5));
        const glm::dmat4 m = oracleMatrix(toDouble(t));
        const Vec3<double> want = glm::dmat3(m) * Vec3<double>(d);
        w.add(maxRelErr(transformVector(t, d), want), i);
        // Moving the transform does not move directions.
        const BasicVQM<T> moved(typename BasicVQM<T>::Unchecked{},
                                t.v() + Vec3<T>(T(100), T(-50), T(7)), t.q(), t.M());
        ASSERT_EQ(transformVector(moved, d), transformVector(t, d));
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
    const BasicVQM<T> shift(Vec3<T>(T(5), T(6), T(7)), Quat<T>(T(1), T(0), T(0), T(0)),
                            Mat3<T>(T(1)));
    EXPECT_EQ(transformVector(shift, Vec3<T>(T(1), T(2), T(3))), Vec3<T>(T(1), T(2), T(3)));
    EXPECT_EQ(transformPoint(shift, Vec3<T>(T(1), T(2), T(3))), Vec3<T>(T(6), T(8), T(10)));
}

TYPED_TEST(Vqm, CastKeepsTheTransform) {
    using T = TypeParam;
    Random rng(3);
    Worst w;
    for (int i = 0; i < 500; ++i) {
        const VQMd d = rng.vqm(true);
        const BasicVQM<T> t = d.cast<T>();
        w.add(matErr(t.toMatrix(), oracleMatrix(d)), i);
        EXPECT_NEAR(double(glm::length(t.q())), 1.0, 2 * double(std::numeric_limits<T>::epsilon()));
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

// ---------------------------------------------------------------------------------------------
// The group (MATH.md 3.4 to 3.6).

TYPED_TEST(Vqm, ComposeMatchesMatrixProductAndNestedApply) {
    using T = TypeParam;
    Random rng(4);
    for (bool general : {false, true}) {
        Worst matrix, nested;
        for (int i = 0; i < kCases; ++i) {
            const BasicVQM<T> t2 = randomVQM<T>(rng, general), t1 = randomVQM<T>(rng, general);
            const Vec3<T> r(rng.vec(-5, 5));
            const BasicVQM<T> c = compose(t2, t1);
            ASSERT_EQ((t2 * t1).toMatrix(), c.toMatrix());
            const glm::dmat4 want = oracleMatrix(toDouble(t2)) * oracleMatrix(toDouble(t1));
            matrix.add(matErr(c.toMatrix(), want), i);
            nested.add(std::max(maxRelErr(c * r, applyMatrix(want, Vec3<double>(r))),
                                maxRelErr(c * r, Vec3<double>(t2 * (t1 * r)))),
                       i);
            EXPECT_NEAR(double(glm::length(c.q())), 1.0,
                        4 * double(std::numeric_limits<T>::epsilon()));
        }
        const char* kind = general ? "general M" : "diagonal M";
        EXPECT_LT(matrix.err, tolerance<T>()) << kind << ", case " << matrix.index;
        EXPECT_LT(nested.err, tolerance<T>()) << kind << ", case " << nested.index;
    }
}

TEST(VqmGroup, ComposedMIsGeneralEvenFromDiagonalInputs) {
    // MATH.md 0.5: composing two diagonal-M VQMs gives off-diagonal entries (up to 3.8).
    Random rng(5);
    double offDiagonal = 0.0, asym = 0.0;
    for (int i = 0; i < 2000; ++i) {
        const VQMd c = compose(rng.vqm(false), rng.vqm(false));
        for (int col = 0; col < 3; ++col)
            for (int row = 0; row < 3; ++row)
                if (col != row) offDiagonal = std::max(offDiagonal, std::abs(c.M()[col][row]));
        asym = std::max(asym, asymmetry(c.M()));
        // det M = det M1 det M2 (MATH.md 3.5) is checked implicitly by the matrix product above.
    }
    EXPECT_GT(offDiagonal, 1.0);
    EXPECT_GT(asym, 0.5);
}

TYPED_TEST(Vqm, Associativity) {
    using T = TypeParam;
    Random rng(6);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const bool general = i % 2 == 1;
        const BasicVQM<T> a = randomVQM<T>(rng, general), b = randomVQM<T>(rng, general),
                          c = randomVQM<T>(rng, general);
        const BasicVQM<T> left = compose(compose(c, b), a);
        const BasicVQM<T> right = compose(c, compose(b, a));
        // Componentwise, q included: both sides normalise the same product q3 q2 q1.
        w.add(vqmErr(left, toDouble(right)), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Vqm, IdentityBothSides) {
    using T = TypeParam;
    Random rng(7);
    Worst w;
    const BasicVQM<T> id = identity<T>();
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, i % 2 == 1);
        const VQMd want = toDouble(t);
        w.add(std::max(vqmErr(compose(id, t), want), vqmErr(compose(t, id), want)), i);
    }
    EXPECT_LT(w.err, 64 * double(std::numeric_limits<T>::epsilon())) << "case " << w.index;
}

TYPED_TEST(Vqm, InverseBothSides) {
    using T = TypeParam;
    Random rng(8);
    Worst left, right, matrix, roundTrip;
    const VQMd id;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, i % 2 == 1);
        const BasicVQM<T> inv = inverse(t).value();
        // Errors scale with |v| and the conditioning of M; measure them relative to |T^-1 v|.
        const double scale = std::max(1.0, double(glm::length(inv.v())));
        left.add(vqmErr(compose(t, inv), id) / scale, i);
        right.add(vqmErr(compose(inv, t), id) / scale, i);
        matrix.add(matErr(inv.toMatrix(), glm::inverse(oracleMatrix(toDouble(t)))), i);
        const Vec3<T> r(rng.vec(-5, 5));
        roundTrip.add(maxRelErr(inv * (t * r), Vec3<double>(r)), i);
    }
    EXPECT_LT(left.err, tolerance<T>()) << "T T^-1, case " << left.index;
    EXPECT_LT(right.err, tolerance<T>()) << "T^-1 T, case " << right.index;
    EXPECT_LT(matrix.err, tolerance<T>()) << "vs glm::inverse, case " << matrix.index;
    EXPECT_LT(roundTrip.err, tolerance<T>()) << "T^-1(T(r)), case " << roundTrip.index;
}

TEST(VqmGroup, InverseFormula) {
    // T^-1 = [-M^-1 R^T v, q^-1, R M^-1 R^T] (MATH.md 3.6), checked against the double oracle.
    Random rng(9);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const VQMd t = rng.vqm(true);
        const VQMd inv = inverse(t).value();
        const glm::dmat3 R = glm::mat3_cast(t.q());
        const glm::dmat3 Minv = glm::inverse(t.M());
        const VQMd want(VQMd::Unchecked{}, -(Minv * (glm::transpose(R) * t.v())),
                        glm::conjugate(t.q()), R * Minv * glm::transpose(R));
        w.add(vqmErr(inv, want), i);
    }
    EXPECT_LT(w.err, kDoubleTol) << "case " << w.index;
}

TYPED_TEST(Vqm, VQSReduction) {
    // For uniform scales the law is the VQS rule [T2(v1), q2 q1, s2 s1] (MATH.md 3.5).
    using T = TypeParam;
    Random rng(10);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const T s1 = T(rng.uniform(0.25, 3)), s2 = T(rng.uniform(0.25, 3));
        const BasicVQM<T> t1 =
            BasicVQM<T>::fromVQS(Vec3<T>(rng.vec(-5, 5)), Quat<T>(rng.unitQuat()), s1).value();
        const BasicVQM<T> t2 =
            BasicVQM<T>::fromVQS(Vec3<T>(rng.vec(-5, 5)), Quat<T>(rng.unitQuat()), s2).value();
        const BasicVQM<T> c = t2 * t1;
        const Vec3<T> v = t2.q() * (s2 * t1.v()) + t2.v();
        const VQMd want(VQMd::Unchecked{}, Vec3<double>(v),
                        Quat<double>(glm::normalize(t2.q() * t1.q())),
                        glm::dmat3(double(s2) * double(s1)));
        w.add(vqmErr(c, want), i);
        EXPECT_TRUE(c.isVQS(tolerance<T>()));
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
    // A non-uniform parent under a rotated child is no VQS.
    const BasicVQM<T> p(Vec3<T>(T(0)), Quat<T>(T(1), T(0), T(0), T(0)),
                        diagonal(Vec3<T>(T(2), T(1), T(1))));
    const BasicVQM<T> ch(Vec3<T>(T(0)), rotZ<T>(45), Mat3<T>(T(1)));
    EXPECT_FALSE((p * ch).isVQS(tolerance<T>()));
}

// ---------------------------------------------------------------------------------------------
// Matrices and the polar decomposition (MATH.md 3.8).

TYPED_TEST(Vqm, FromMatrixRoundTripAnyDeterminant) {
    using T = TypeParam;
    Random rng(13);
    Worst roundTrip, symmetric, unit;
    int negative = 0;
    for (int i = 0; i < kCases; ++i) {
        const Mat4<T> A(oracleMatrix(rng.vec(-5, 5), rng.unitQuat(), rng.generalMatrix()));
        const glm::dmat4 Ad(A);
        const BasicVQM<T> t = fromMatrix(A).value();
        roundTrip.add(matErr(t.toMatrix(), Ad), i);
        const glm::dmat3 M(t.M());
        symmetric.add(asymmetry(M), i);
        unit.add(std::abs(double(glm::length(t.q())) - 1.0), i);
        // The reflection lives in M: M is positive definite for det > 0, negative definite below.
        const double det = glm::determinant(glm::dmat3(Ad));
        if (det < 0) ++negative;
        ASSERT_TRUE(positiveDefinite(det > 0 ? M : -M)) << "case " << i << ", det " << det;
    }
    EXPECT_GT(negative, kCases / 3);
    EXPECT_LT(roundTrip.err, tolerance<T>()) << "case " << roundTrip.index;
    EXPECT_LT(symmetric.err, tolerance<T>()) << "case " << symmetric.index;
    EXPECT_LT(unit.err, 4 * double(std::numeric_limits<T>::epsilon())) << "case " << unit.index;
}

TYPED_TEST(Vqm, FromMatrixOfPositiveTRSRecoversRotationAndScale) {
    using T = TypeParam;
    Random rng(14);
    Worst w;
    for (int i = 0; i < kCases; ++i) {
        const Vec3<double> v = rng.vec(-5, 5), s = rng.vec(0.25, 3);
        const Quat<T> q0(rng.unitQuat());
        const Mat4<T> A(oracleMatrix(v, Quat<double>(q0), diagonal(s)));
        const BasicVQM<T> t = fromMatrix(A).value();
        w.add(std::max({quatErrUpToSign(t.q(), Quat<double>(q0)), matErr(t.M(), diagonal(s)),
                        maxRelErr(t.v(), Vec3<double>(Vec3<T>(v)))}),
              i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Vqm, FromMatrixSingularFallbackIsExact) {
    using T = TypeParam;
    Random rng(15);
    const auto check = [](const Mat4<T>& A, const char* what) {
        const BasicVQM<T> t = fromMatrix(A).value();
        EXPECT_EQ(t.q().w, T(1)) << what;
        EXPECT_EQ(t.M(), Mat3<T>(A)) << what;
        EXPECT_EQ(t.toMatrix(), A) << what;  // exact: R = I
    };
    Mat4<T> zero(T(0));
    zero[3] = Vec4<T>(T(1), T(2), T(3), T(1));
    check(zero, "zero L");
    for (int i = 0; i < 200; ++i) {
        // Rank 2 and rank 1 linear parts: one zero scale, then two.
        const Vec3<double> s2(rng.uniform(0.5, 2), 0.0, rng.uniform(0.5, 2));
        const Vec3<double> s1(0.0, 0.0, rng.uniform(0.5, 2));
        const Quat<double> q = rng.unitQuat();
        const Vec3<double> v = rng.vec(-5, 5);
        check(Mat4<T>(oracleMatrix(v, q, diagonal(s2))), "rank 2");
        check(Mat4<T>(oracleMatrix(v, q, diagonal(s1))), "rank 1");
        // Dependent columns: c2 = c0 + c1.
        Mat3<double> L = rng.generalMatrix();
        L[2] = L[0] + L[1];
        Mat4<T> A{Mat4<double>(L)};
        A[3] = Vec4<T>(Vec4<double>(v, 1.0));
        check(A, "dependent columns");
    }
}

TYPED_TEST(Vqm, CanonicalFormOfEquivalentRepresentations) {
    using T = TypeParam;
    Random rng(16);
    Worst same, keeps;
    for (int i = 0; i < kCases; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, i % 2 == 1);
        const Quat<T> p(rng.unitQuat());
        const BasicVQM<T> equivalent = reparametrised(t, p);
        const BasicVQM<T> negated(t.v(), -t.q(), t.M());
        const BasicVQM<T> c = canonical(t);
        same.add(std::max(vqmErr(canonical(equivalent), toDouble(c)),
                          vqmErr(canonical(negated), toDouble(c))),
                 i);
        keeps.add(matErr(c.toMatrix(), oracleMatrix(toDouble(t))), i);
        // The double cover is fixed: w >= 0.
        ASSERT_GE(c.q().w, T(0)) << "case " << i;
        ASSERT_LT(asymmetry(glm::dmat3(c.M())), tolerance<T>()) << "case " << i;
    }
    EXPECT_LT(same.err, tolerance<T>()) << "case " << same.index;
    EXPECT_LT(keeps.err, tolerance<T>()) << "case " << keeps.index;
}

TEST(VqmCanonical, EquivalentRepresentationsDifferComponentwise) {
    // The reason canonical() exists: the components of equivalent VQMs are far apart.
    Random rng(17);
    const VQMd t = rng.vqm(false);
    const VQMd e = reparametrised(t, rng.unitQuat());
    EXPECT_GT(vqmErr(e, t), 0.1);
    EXPECT_TRUE(approxEqual(e, t, kDoubleTol));
}

TYPED_TEST(Vqm, ApproxEqualComparesMatrices) {
    using T = TypeParam;
    Random rng(18);
    const T tol = tolerance<T>();
    for (int i = 0; i < 1000; ++i) {
        const BasicVQM<T> t = randomVQM<T>(rng, i % 2 == 1);
        ASSERT_TRUE(approxEqual(t, t, T(0)));
        ASSERT_TRUE(approxEqual(t, reparametrised(t, Quat<T>(rng.unitQuat())), tol))
            << "case " << i;
        ASSERT_TRUE(approxEqual(t, BasicVQM<T>(t.v(), -t.q(), t.M()), tol)) << "case " << i;
        // A translation change of 10 tolerances (relative) is a different transform; 0.1 is not.
        const T big = T(10) * tol * std::max(T(1), std::abs(t.v().x));
        const T small = T(0.1) * tol * std::max(T(1), std::abs(t.v().x));
        ASSERT_FALSE(
            approxEqual(t, BasicVQM<T>(t.v() + Vec3<T>(big, T(0), T(0)), t.q(), t.M()), tol))
            << i;
        ASSERT_TRUE(
            approxEqual(t, BasicVQM<T>(t.v() + Vec3<T>(small, T(0), T(0)), t.q(), t.M()), tol))
            << i;
        // A different scale is a different transform.
        ASSERT_FALSE(approxEqual(t, BasicVQM<T>(t.v(), t.q(), T(1.01) * t.M()), tol)) << i;
    }
}

// ---------------------------------------------------------------------------------------------
// Normals (MATH.md 3.10).

TYPED_TEST(Vqm, NormalsStayPerpendicularUnderNonUniformAndNegativeScale) {
    using T = TypeParam;
    Random rng(19);
    Worst perpendicular, unit;
    double naiveWorst = 0.0;
    int negative = 0;
    for (int i = 0; i < kCases; ++i) {
        // Alternate: general M (about half reflections), and signed non-uniform diagonals.
        Mat3<double> M = rng.generalMatrix();
        if (i % 2 == 0) {
            Vec3<double> s = rng.vec(0.25, 3);
            if (rng.integer(0, 1)) s.x = -s.x;
            if (rng.integer(0, 1)) s.z = -s.z;
            M = diagonal(s);
        }
        const BasicVQM<T> t(Vec3<T>(rng.vec(-5, 5)), Quat<T>(rng.unitQuat()), Mat3<T>(M));
        const VQMd td = toDouble(t);
        if (glm::determinant(td.M()) < 0) ++negative;
        const Vec3<double> n = glm::normalize(rng.vec(-1, 1));
        const Vec3<double> helper =
            std::abs(n.x) < 0.6 ? Vec3<double>(1, 0, 0) : Vec3<double>(0, 1, 0);
        const Vec3<double> t1 = glm::normalize(glm::cross(n, helper)), t2 = glm::cross(n, t1);
        const Vec3<T> got = transformNormal(t, Vec3<T>(n)).value();
        const Vec3<double> g(got);
        for (const Vec3<double>& tangent : {t1, t2}) {
            const Vec3<double> lt = transformVector(td, tangent);
            perpendicular.add(std::abs(glm::dot(g, lt)) / glm::length(lt), i);
            const Vec3<double> naive = glm::normalize(transformVector(td, n));
            naiveWorst = std::max(naiveWorst, std::abs(glm::dot(naive, lt)) / glm::length(lt));
        }
        unit.add(std::abs(glm::length(g) - 1.0), i);
        // Still on the outside: the transformed offset L n along the old normal is in front.
        ASSERT_GT(glm::dot(g, transformVector(td, n)), 0.0) << "case " << i;
        // normalMatrix is what transformNormal applies before normalising: R M^-T.
        const Vec3<T> raw = normalMatrix(t).value() * Vec3<T>(n);
        ASSERT_LT(maxRelErr(raw / glm::length(raw), g), tolerance<T>()) << "case " << i;
    }
    EXPECT_GT(negative, kCases / 4);
    EXPECT_LT(perpendicular.err, tolerance<T>()) << "case " << perpendicular.index;
    EXPECT_LT(unit.err, tolerance<T>()) << "case " << unit.index;
    // The naive q (M n) q^-1 is far from perpendicular (MATH.md: up to 0.997).
    EXPECT_GT(naiveWorst, 0.9);
}

// ---------------------------------------------------------------------------------------------
// Interpolation (MATH.md 3.11).

// A key whose M has a positive determinant (so log-space blending applies).
template <typename T>
BasicVQM<T> positiveKey(Random& rng, bool general) {
    BasicVQM<T> t = randomVQM<T>(rng, general);
    if (glm::determinant(t.M()) < T(0)) t = BasicVQM<T>(t.v(), t.q(), -t.M());
    return t;
}

TYPED_TEST(Vqm, InterpolationEndpointsReproduceKeys) {
    using T = TypeParam;
    Random rng(20);
    for (int i = 0; i < 1000; ++i) {
        const bool general = i % 2 == 1;
        const BasicVQM<T> a = positiveKey<T>(rng, general), b = positiveKey<T>(rng, general);
        for (ScaleBlend blend : {ScaleBlend::linear, ScaleBlend::log}) {
            const BasicVQM<T> at0 = interpolate(a, b, T(0), blend).value();
            const BasicVQM<T> at1 = interpolate(a, b, T(1), blend).value();
            ASSERT_TRUE(approxEqual(at0, a, tolerance<T>()))
                << "case " << i << " blend " << int(blend);
            ASSERT_TRUE(approxEqual(at1, b, tolerance<T>()))
                << "case " << i << " blend " << int(blend);
        }
        // Linear also for keys of any determinant sign.
        const BasicVQM<T> c = randomVQM<T>(rng, true), d = randomVQM<T>(rng, true);
        ASSERT_TRUE(
            approxEqual(interpolate(c, d, T(0), ScaleBlend::linear).value(), c, tolerance<T>()))
            << i;
        ASSERT_TRUE(
            approxEqual(interpolate(c, d, T(1), ScaleBlend::linear).value(), d, tolerance<T>()))
            << i;
    }
}

TYPED_TEST(Vqm, InterpolationAgreesOnEquivalentRepresentations) {
    using T = TypeParam;
    Random rng(21);
    Worst w;
    double rawDiff = 0.0;
    for (int i = 0; i < 1000; ++i) {
        const BasicVQM<T> a = positiveKey<T>(rng, i % 2 == 1), b = positiveKey<T>(rng, i % 2 == 1);
        const BasicVQM<T> a2 = reparametrised(a, Quat<T>(rng.unitQuat()));
        const BasicVQM<T> b2 =
            reparametrised(BasicVQM<T>(b.v(), -b.q(), b.M()), Quat<T>(rng.unitQuat()));
        const T t = T(rng.uniform(0, 1));
        for (ScaleBlend blend : {ScaleBlend::linear, ScaleBlend::log}) {
            const BasicVQM<T> x = interpolate(a, b, t, blend).value();
            const BasicVQM<T> y = interpolate(a2, b2, t, blend).value();
            w.add(std::max(matErr(x.toMatrix(), glm::dmat4(y.toMatrix())), vqmErr(x, toDouble(y))),
                  i);
        }
        // Blending the raw components instead depends on the representation.
        if constexpr (std::is_same_v<T, double>) {
            const auto raw = [t](const VQMd& p, const VQMd& q) {
                return VQMd(glm::mix(p.v(), q.v(), t), glm::slerp(p.q(), q.q(), t),
                            (1 - t) * p.M() + t * q.M());
            };
            rawDiff = std::max(rawDiff, maxAbsDiff(raw(a, b).toMatrix(), raw(a2, b2).toMatrix()));
        }
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
    if constexpr (std::is_same_v<T, double>) {
        EXPECT_GT(rawDiff, 1.0);
    }
}

TYPED_TEST(Vqm, LogBlendOfDiagonalKeysIsPerAxisElerp) {
    using T = TypeParam;
    Random rng(22);
    Worst w;
    for (int i = 0; i < 2000; ++i) {
        const Vec3<double> s0 = rng.vec(0.25, 3), s1 = rng.vec(0.25, 3);
        const Vec3<T> v0(rng.vec(-5, 5)), v1(rng.vec(-5, 5));
        const Quat<T> q0(rng.unitQuat()), q1(rng.unitQuat());
        const BasicVQM<T> a = BasicVQM<T>::fromTRS(v0, q0, Vec3<T>(s0)).value();
        const BasicVQM<T> b = BasicVQM<T>::fromTRS(v1, q1, Vec3<T>(s1)).value();
        const double t = double(T(rng.uniform(0, 1)));
        const BasicVQM<T> x = interpolate(a, b, T(t)).value();  // log is the default
        const Vec3<double> s0t{Vec3<T>(s0)}, s1t{Vec3<T>(s1)};
        const Vec3<double> elerp(std::pow(s0t.x, 1 - t) * std::pow(s1t.x, t),
                                 std::pow(s0t.y, 1 - t) * std::pow(s1t.y, t),
                                 std::pow(s0t.z, 1 - t) * std::pow(s1t.z, t));
        // Independent slerp along the shortest arc, in double.
        Quat<double> qa(q0), qb(q1);
        if (qa.w < 0) qa = -qa;
        if (glm::dot(qa, qb) < 0) qb = -qb;
        const double angle = std::acos(std::min(1.0, glm::dot(qa, qb)));
        const Quat<double> qt =
            angle < 1e-9
                ? qa
                : (std::sin((1 - t) * angle) * qa + std::sin(t * angle) * qb) / std::sin(angle);
        const glm::dmat4 want =
            oracleMatrix(glm::mix(Vec3<double>(v0), Vec3<double>(v1), t), qt, diagonal(elerp));
        w.add(std::max(matErr(x.M(), diagonal(elerp)), matErr(x.toMatrix(), want)), i);
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Vqm, OneToFourMidpoint) {
    using T = TypeParam;
    const Quat<T> q = rotZ<T>(30);
    const BasicVQM<T> a(Vec3<T>(T(0)), q, Mat3<T>(T(1)));
    const BasicVQM<T> b(Vec3<T>(T(2), T(0), T(0)), q, Mat3<T>(T(4)));
    const BasicVQM<T> logMid = interpolate(a, b, T(0.5), ScaleBlend::log).value();
    const BasicVQM<T> linMid = interpolate(a, b, T(0.5), ScaleBlend::linear).value();
    expectDiagonal(logMid.M(), 2, 2, 2, 8 * exactTol<T>());
    expectDiagonal(linMid.M(), 2.5, 2.5, 2.5, 8 * exactTol<T>());
    expectVec(logMid.v(), 1, 0, 0, exactTol<T>());
    EXPECT_LT(quatErrUpToSign(logMid.q(), Quat<double>(q)), tolerance<T>());
}

TYPED_TEST(Vqm, InterpolationTakesTheShortestArc) {
    using T = TypeParam;
    Random rng(23);
    for (int i = 0; i < 500; ++i) {
        const BasicVQM<T> a = positiveKey<T>(rng, true), b = positiveKey<T>(rng, true);
        const BasicVQM<T> bNeg(b.v(), -b.q(), b.M());
        const T t = T(rng.uniform(0, 1));
        ASSERT_TRUE(approxEqual(interpolate(a, b, t).value(), interpolate(a, bNeg, t).value(),
                                tolerance<T>()))
            << i;
    }
    // Rz(200) is Rz(-160): halfway from the identity is Rz(-80), not Rz(100). Same for -q.
    const BasicVQM<T> a;
    for (T sign : {T(1), T(-1)}) {
        const BasicVQM<T> b(Vec3<T>(T(0)), sign * rotZ<T>(200), Mat3<T>(T(1)));
        const BasicVQM<T> mid = interpolate(a, b, T(0.5)).value();
        expectVec(mid * Vec3<T>(T(1), T(0), T(0)), std::cos(-80 * kPi / 180),
                  std::sin(-80 * kPi / 180), 0, 16 * exactTol<T>());
    }
    // Rz(170) and Rz(-170) are canonical (w > 0) yet on opposite hemispheres (dot < 0): the
    // shortest arc passes through Rz(180), not back through the identity.
    const BasicVQM<T> p(Vec3<T>(T(0)), rotZ<T>(170), Mat3<T>(T(1)));
    const BasicVQM<T> m(Vec3<T>(T(0)), rotZ<T>(-170), Mat3<T>(T(1)));
    const BasicVQM<T> half = interpolate(p, m, T(0.5)).value();
    expectVec(half * Vec3<T>(T(1), T(0), T(0)), -1, 0, 0, 16 * exactTol<T>());
    const BasicVQM<T> quarter = interpolate(p, m, T(0.25)).value();
    expectVec(quarter * Vec3<T>(T(1), T(0), T(0)), std::cos(175 * kPi / 180),
              std::sin(175 * kPi / 180), 0, 16 * exactTol<T>());
}

TYPED_TEST(Vqm, LogBlendOfNonDiagonalKeys) {
    // Keys S and S^3 (S SPD, not diagonal) commute: exp((1-t) log S + 3t log S) = S^(1+2t).
    // At t = 0.5 that is S^2. Reflected keys -S and -S^3 give -S^2.
    using T = TypeParam;
    Random rng(24);
    Worst w;
    for (int i = 0; i < 1000; ++i) {
        const glm::dmat3 R = glm::mat3_cast(rng.unitQuat());
        const glm::dmat3 S = R * diagonal(rng.vec(0.5, 1.6)) * glm::transpose(R);
        for (double sign : {1.0, -1.0}) {
            const BasicVQM<T> a(Vec3<T>(T(0)), Quat<T>(T(1), T(0), T(0), T(0)), Mat3<T>(sign * S));
            const BasicVQM<T> b(Vec3<T>(T(0)), Quat<T>(T(1), T(0), T(0), T(0)),
                                Mat3<T>(sign * S * S * S));
            const BasicVQM<T> mid = interpolate(a, b, T(0.5)).value();
            w.add(matErr(mid.toMatrix(), glm::dmat4(sign * S * S)), i);
            // Linear and log blends both stay symmetric definite for same-sign keys.
            for (ScaleBlend blend : {ScaleBlend::linear, ScaleBlend::log}) {
                const glm::dmat3 M(interpolate(a, b, T(rng.uniform(0, 1)), blend).value().M());
                ASSERT_LT(asymmetry(M), tolerance<T>() * 8) << i;
                ASSERT_TRUE(positiveDefinite(sign * M)) << i;
            }
        }
    }
    EXPECT_LT(w.err, tolerance<T>()) << "case " << w.index;
}

TYPED_TEST(Vqm, LogBlendRefusesMixedSignsLinearWorks) {
    using T = TypeParam;
    const BasicVQM<T> a(Vec3<T>(T(0)), rotZ<T>(10), diagonal(Vec3<T>(T(1), T(2), T(3))));
    const BasicVQM<T> mirrored(Vec3<T>(T(1)), rotZ<T>(50), diagonal(Vec3<T>(T(-1), T(2), T(3))));
    const auto log = interpolate(a, mirrored, T(0.5), ScaleBlend::log);
    ASSERT_FALSE(log.ok());
    EXPECT_EQ(log.error().code, Errc::invalid_argument);
    EXPECT_NE(log.error().message.find("linear"), std::string::npos) << log.error().message;
    EXPECT_THROW((void)log.value(), Exception);
    // Singular keys have no logarithm either.
    const BasicVQM<T> flat(Vec3<T>(T(0)), rotZ<T>(10), diagonal(Vec3<T>(T(1), T(0), T(3))));
    EXPECT_EQ(interpolate(a, flat, T(0.5), ScaleBlend::log).error().code, Errc::invalid_argument);

    for (const BasicVQM<T>& b : {mirrored, flat}) {
        for (T t : {T(0), T(0.25), T(0.5), T(1)}) {
            const auto lin = interpolate(a, b, t, ScaleBlend::linear);
            ASSERT_TRUE(lin.ok()) << double(t);
            EXPECT_TRUE(detail::finite(lin->M()));
            if (t == T(0)) {
                EXPECT_TRUE(approxEqual(*lin, a, tolerance<T>()));
            }
            if (t == T(1)) {
                EXPECT_TRUE(approxEqual(*lin, b, tolerance<T>()));
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Invalid inputs: each returns its Errc (and the throwing constructor throws).

template <typename T>
void expectInvalid(const Vec3<T>& v, const Quat<T>& q, const Mat3<T>& M, Errc code) {
    const auto r = BasicVQM<T>::make(v, q, M);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, code) << r.error().message;
    EXPECT_FALSE(r.error().message.empty());
    try {
        const BasicVQM<T> t(v, q, M);
        ADD_FAILURE() << "the constructor did not throw";
    } catch (const Exception& e) {
        EXPECT_EQ(e.error().code, code);
        EXPECT_EQ(std::string(e.what()), e.error().message);
    }
}

TYPED_TEST(Vqm, InvalidQuaternion) {
    using T = TypeParam;
    const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
    const Vec3<T> v(T(1));
    const Mat3<T> M(T(1));
    expectInvalid(v, quatWXYZ(T(0), T(0), T(0), T(0)), M, Errc::zero_quaternion);
    expectInvalid(v, quatWXYZ(T(-0.0), T(0), T(-0.0), T(0)), M, Errc::zero_quaternion);
    expectInvalid(v, quatWXYZ(nan, T(0), T(0), T(0)), M, Errc::non_finite);
    expectInvalid(v, quatWXYZ(T(1), T(0), nan, T(0)), M, Errc::non_finite);
    expectInvalid(v, quatWXYZ(T(1), inf, T(0), T(0)), M, Errc::non_finite);
    expectInvalid(v, quatWXYZ(T(0), T(0), T(0), -inf), M, Errc::non_finite);
    EXPECT_EQ(BasicVQM<T>::fromVQS(v, quatWXYZ(T(0), T(0), T(0), T(0)), T(1)).error().code,
              Errc::zero_quaternion);
    EXPECT_EQ(BasicVQM<T>::fromTRS(v, quatWXYZ(nan, T(0), T(0), T(0)), v).error().code,
              Errc::non_finite);
}

TYPED_TEST(Vqm, InvalidTranslationOrScale) {
    using T = TypeParam;
    const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
    const Quat<T> q(T(1), T(0), T(0), T(0));
    expectInvalid(Vec3<T>(T(0), nan, T(0)), q, Mat3<T>(T(1)), Errc::non_finite);
    expectInvalid(Vec3<T>(inf, T(0), T(0)), q, Mat3<T>(T(1)), Errc::non_finite);
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) {
            Mat3<T> M(T(1));
            M[c][r] = (c + r) % 2 ? nan : -inf;
            expectInvalid(Vec3<T>(T(0)), q, M, Errc::non_finite);
        }
    EXPECT_EQ(BasicVQM<T>::fromVQS(Vec3<T>(T(0)), q, nan).error().code, Errc::non_finite);
    EXPECT_EQ(BasicVQM<T>::fromTRS(Vec3<T>(T(0)), q, Vec3<T>(T(1), inf, T(1))).error().code,
              Errc::non_finite);
    // A singular M is a valid transform (zero scale): it can be applied and composed.
    EXPECT_TRUE(BasicVQM<T>::make(Vec3<T>(T(0)), q, Mat3<T>(T(0))).ok());
}

TYPED_TEST(Vqm, InverseOfSingularMatrix) {
    using T = TypeParam;
    const Quat<T> q = rotZ<T>(30);
    Mat3<T> dependent(T(1), T(2), T(3), T(-1), T(0.5), T(2), T(0), T(2.5), T(5));  // c2 = c0 + c1
    Mat3<T> rank1(T(0));
    rank1[0] = Vec3<T>(T(1), T(2), T(3));
    rank1[2] = T(2) * rank1[0];
    for (const Mat3<T>& M :
         {Mat3<T>(T(0)), diagonal(Vec3<T>(T(1), T(0), T(1))), dependent, rank1}) {
        const auto inv = inverse(BasicVQM<T>(Vec3<T>(T(1)), q, M));
        ASSERT_FALSE(inv.ok());
        EXPECT_EQ(inv.error().code, Errc::singular_matrix) << inv.error().message;
        EXPECT_THROW((void)inv.value(), Exception);
    }
    // Singularity is relative to M's size: a uniformly tiny M is still invertible.
    const auto small = inverse(BasicVQM<T>(Vec3<T>(T(1)), q, Mat3<T>(T(1e-3))));
    ASSERT_TRUE(small.ok());
    EXPECT_NEAR(double(small->M()[0][0]), 1e3, 1e3 * tolerance<T>());
}

TYPED_TEST(Vqm, NormalOfSingularMatrixOrZeroNormal) {
    using T = TypeParam;
    const BasicVQM<T> flat(Vec3<T>(T(0)), rotZ<T>(30), diagonal(Vec3<T>(T(1), T(1), T(0))));
    const auto n = transformNormal(flat, Vec3<T>(T(0), T(0), T(1)));
    ASSERT_FALSE(n.ok());
    EXPECT_EQ(n.error().code, Errc::singular_matrix);
    EXPECT_EQ(normalMatrix(flat).error().code, Errc::singular_matrix);
    const auto zero = transformNormal(BasicVQM<T>(), Vec3<T>(T(0)));
    ASSERT_FALSE(zero.ok());
    EXPECT_EQ(zero.error().code, Errc::invalid_argument);
}

TYPED_TEST(Vqm, FromMatrixRefusesProjectiveAndNonFinite) {
    using T = TypeParam;
    const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
    const Mat4<T> good =
        BasicVQM<T>(Vec3<T>(T(1), T(2), T(3)), rotZ<T>(30), Mat3<T>(T(2))).toMatrix();
    ASSERT_TRUE(fromMatrix(good).ok());
    for (int c = 0; c < 4; ++c) {
        Mat4<T> p = good;
        p[c][3] += T(0.25);  // the bottom row, m[col][3]
        const auto r = fromMatrix(p);
        ASSERT_FALSE(r.ok()) << "column " << c;
        EXPECT_EQ(r.error().code, Errc::projective_matrix) << r.error().message;
    }
    Mat4<T> perspective(T(1));
    perspective[2][3] = T(-1);
    perspective[3][3] = T(0);
    EXPECT_EQ(fromMatrix(perspective).error().code, Errc::projective_matrix);
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) {
            Mat4<T> bad = good;
            bad[c][r] = (c + r) % 2 ? nan : inf;
            const auto res = fromMatrix(bad);
            ASSERT_FALSE(res.ok()) << c << "," << r;
            EXPECT_EQ(res.error().code, Errc::non_finite) << c << "," << r;
        }
}

TYPED_TEST(Vqm, QuatAxisAngleRefusesZeroOrNonFiniteAxis) {
    using T = TypeParam;
    const T nan = std::numeric_limits<T>::quiet_NaN(), inf = std::numeric_limits<T>::infinity();
    const auto zero = quatAxisAngle(Vec3<T>(T(0)), T(1));
    ASSERT_FALSE(zero.ok());
    EXPECT_EQ(zero.error().code, Errc::invalid_argument);
    EXPECT_NE(zero.error().message.find("axis"), std::string::npos);
    EXPECT_EQ(quatAxisAngle(Vec3<T>(T(0), nan, T(1)), T(1)).error().code, Errc::non_finite);
    EXPECT_EQ(quatAxisAngle(Vec3<T>(T(0), T(0), inf), T(1)).error().code, Errc::non_finite);
    EXPECT_EQ(quatAxisAngle(Vec3<T>(T(0), T(0), T(1)), nan).error().code, Errc::non_finite);
}

TYPED_TEST(Vqm, InterpolationRefusesNonFiniteParameter) {
    using T = TypeParam;
    const BasicVQM<T> a, b(Vec3<T>(T(1)), rotZ<T>(30), Mat3<T>(T(2)));
    for (ScaleBlend blend : {ScaleBlend::linear, ScaleBlend::log}) {
        EXPECT_EQ(interpolate(a, b, std::numeric_limits<T>::quiet_NaN(), blend).error().code,
                  Errc::non_finite);
        EXPECT_EQ(interpolate(a, b, std::numeric_limits<T>::infinity(), blend).error().code,
                  Errc::non_finite);
    }
}

TEST(VqmErrors, ErrcNamesAndStatus) {
    for (Errc c :
         {Errc::invalid_argument, Errc::zero_quaternion, Errc::non_finite, Errc::singular_matrix,
          Errc::projective_matrix, Errc::hierarchy_cycle, Errc::index_out_of_range,
          Errc::size_mismatch, Errc::io, Errc::parse, Errc::device, Errc::unsupported})
        EXPECT_STRNE(errcName(c), "unknown error");
    const Status ok;
    EXPECT_TRUE(ok.ok());
    EXPECT_NO_THROW(ok.throwIfError());
    const Status bad = makeError(Errc::io, "disk on fire");
    EXPECT_FALSE(bad.ok());
    EXPECT_EQ(bad.error().code, Errc::io);
    EXPECT_THROW(bad.throwIfError(), Exception);
}

}  // namespace
}  // namespace vqm::test
