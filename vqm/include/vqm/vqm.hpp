// The VQM transform T = [v, q, M] (translation, unit quaternion, scale/shear matrix) of
// Zaldivar (2016), implemented by the checked specification in docs/MATH.md (a copy of
// shared/design/MATH.md, cited by section below).
//
// Conventions (MATH.md 2):
//   - Hamilton quaternions; glm::qua is constructed (w, x, y, z). Never rely on its memory order
//     (x, y, z, w) or on operator[]; build quaternions with quatWXYZ() or the named factories.
//   - Column vectors: p' = A p. GLM matrices are column-major, m[col][row].
//   - M is a general 3x3 (after composition it is no longer diagonal, MATH.md 3.5).
//   - compose(parent, child) = parent * child applies the child first.
//
// Composition uses the exact group law of MATH.md 3.5, NOT the tutorial's formula (2):
// formula (2) stores the whole linear part R2 M2 R1 M1 as M, so formula (1) then rotates by
// q2 q1 a second time (MATH.md erratum E8). vqm::paper::formula2() keeps the wrong law only so
// that tests can show it is wrong.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "vqm/result.hpp"

namespace vqm {

template <typename T>
using Vec3 = glm::vec<3, T, glm::defaultp>;
template <typename T>
using Vec4 = glm::vec<4, T, glm::defaultp>;
template <typename T>
using Quat = glm::qua<T, glm::defaultp>;
template <typename T>
using Mat3 = glm::mat<3, 3, T, glm::defaultp>;
template <typename T>
using Mat4 = glm::mat<4, 4, T, glm::defaultp>;

// The only quaternion constructor vqm code uses: arguments in (w, x, y, z) order.
template <typename T>
constexpr Quat<T> quatWXYZ(T w, T x, T y, T z) {
    return Quat<T>(w, x, y, z);
}

// Rotation by `radians` about `axis` (need not be unit; must be non-zero and finite).
template <typename T>
Result<Quat<T>> quatAxisAngle(const Vec3<T>& axis, T radians);

// Scale/shear matrix diag(sx, sy, sz).
template <typename T>
constexpr Mat3<T> diagonal(const Vec3<T>& s) {
    return Mat3<T>(s.x, T(0), T(0), T(0), s.y, T(0), T(0), T(0), s.z);
}

namespace detail {
template <typename T>
bool finite(const Vec3<T>& a) {
    return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
}
template <typename T>
bool finite(const Quat<T>& q) {
    return std::isfinite(q.w) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
}
template <typename T, int C, int R>
bool finite(const glm::mat<C, R, T, glm::defaultp>& m) {
    for (int c = 0; c < C; ++c)
        for (int r = 0; r < R; ++r)
            if (!std::isfinite(m[c][r])) return false;
    return true;
}
// Normalises q, or reports why it cannot be a rotation.
template <typename T>
Result<Quat<T>> normalizedRotation(const Quat<T>& q) {
    if (!finite(q))
        return makeError(Errc::non_finite, "quaternion has a NaN or infinite component");
    // Scale first so that tiny or huge (but finite) quaternions normalise without under/overflow.
    const T big = std::max({std::abs(q.w), std::abs(q.x), std::abs(q.y), std::abs(q.z)});
    if (!(big > T(0)))
        return makeError(Errc::zero_quaternion, "quaternion is zero: it is no rotation");
    const Quat<T> s(q.w / big, q.x / big, q.y / big, q.z / big);
    return glm::normalize(s);
}
}  // namespace detail

template <typename T>
class BasicVQM {
  public:
    using Scalar = T;
    using Vec = Vec3<T>;
    using Q = Quat<T>;
    using Mat = Mat3<T>;

    // The identity [0, (1,0,0,0), I] (paper's default constructor; MATH.md 3.4).
    BasicVQM() = default;

    // [v, q, M] with q normalised (paper Listing 1). Throws vqm::Exception on a zero or
    // non-finite q or a non-finite v or M; use make() for a Result instead.
    BasicVQM(const Vec& v, const Q& q, const Mat& M) : BasicVQM(make(v, q, M).value()) {}

    static Result<BasicVQM> make(const Vec& v, const Q& q, const Mat& M) {
        if (!detail::finite(v))
            return makeError(Errc::non_finite, "translation has a NaN or infinite component");
        if (!detail::finite(M))
            return makeError(Errc::non_finite, "scale matrix M has a NaN or infinite entry");
        auto unit = detail::normalizedRotation(q);
        if (!unit) return unit.error();
        return BasicVQM(Unchecked{}, v, *unit, M);
    }
    // VQS: uniform scale s (MATH.md 3.5, the special case M = s I).
    static Result<BasicVQM> fromVQS(const Vec& v, const Q& q, T s) { return make(v, q, Mat(s)); }
    // Translation, rotation and per-axis scale: T(r) = q (diag(s) r) q^-1 + v.
    static Result<BasicVQM> fromTRS(const Vec& v, const Q& q, const Vec& scale) {
        return make(v, q, diagonal(scale));
    }
    // For code that has already normalised q and checked finiteness (compose, inverse).
    struct Unchecked {};
    BasicVQM(Unchecked, const Vec& v, const Q& q, const Mat& M) : v_(v), q_(q), M_(M) {}

    const Vec& v() const { return v_; }
    const Q& q() const { return q_; }
    const Mat& M() const { return M_; }

    // True when M is a uniform scale s I, i.e. this VQM is a VQS.
    bool isVQS(T tolerance = T(0)) const;

    // Formula (1): T(r) = q (M r) q^-1 + v.
    Vec operator*(const Vec& r) const { return q_ * (M_ * r) + v_; }
    // Concatenation, parent * child (MATH.md 3.5).
    BasicVQM operator*(const BasicVQM& child) const;

    // The affine 4x4 [[R M, v], [0, 1]] with the full M (MATH.md 3.7; the paper's ToMatrix()
    // copies only M's diagonal, erratum E18).
    Mat4<T> toMatrix() const;

    template <typename U>
    BasicVQM<U> cast() const {
        return BasicVQM<U>(typename BasicVQM<U>::Unchecked{}, Vec3<U>(v_),
                           glm::normalize(Quat<U>(q_)), Mat3<U>(M_));
    }

  private:
    Vec v_{T(0)};
    Q q_{T(1), T(0), T(0), T(0)};
    Mat M_{T(1)};
};

using VQM = BasicVQM<float>;
using VQMd = BasicVQM<double>;

// ---------------------------------------------------------------------------------------------
// Applying a transform (MATH.md 3.2, 3.10).

template <typename T>
Vec3<T> transformPoint(const BasicVQM<T>& t, const Vec3<T>& p) {
    return t.q() * (t.M() * p) + t.v();
}
template <typename T>
Vec3<T> transformVector(const BasicVQM<T>& t, const Vec3<T>& d) {
    return t.q() * (t.M() * d);
}
// Normals by the inverse transpose: n' = normalize(q (M^-T n) q^-1). Correct under non-uniform
// and negative scale (M^-T keeps the outward side). Fails for a singular M or a zero normal.
template <typename T>
Result<Vec3<T>> transformNormal(const BasicVQM<T>& t, const Vec3<T>& n);
// The matrix that transformNormal multiplies by before normalising: R M^-T.
template <typename T>
Result<Mat3<T>> normalMatrix(const BasicVQM<T>& t);

// ---------------------------------------------------------------------------------------------
// The group (MATH.md 3.4 to 3.6).

template <typename T>
BasicVQM<T> identity() {
    return BasicVQM<T>();
}

// parent o child: v = parent(child.v), q = qp qc, M = Rc^T Mp Rc Mc. q is renormalised.
template <typename T>
BasicVQM<T> compose(const BasicVQM<T>& parent, const BasicVQM<T>& child) {
    const Mat3<T> Rc = glm::mat3_cast(child.q());
    return BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, transformPoint(parent, child.v()),
                       glm::normalize(parent.q() * child.q()),
                       glm::transpose(Rc) * (parent.M() * (Rc * child.M())));
}
template <typename T>
BasicVQM<T> BasicVQM<T>::operator*(const BasicVQM& child) const {
    return compose(*this, child);
}

// T^-1 = [-M^-1 R^T v, q^-1, R M^-1 R^T]. Fails when M is singular (relative to its size).
template <typename T>
Result<BasicVQM<T>> inverse(const BasicVQM<T>& t);

// ---------------------------------------------------------------------------------------------
// Matrices (MATH.md 3.7, 3.8).

template <typename T>
Mat4<T> toMatrix(const BasicVQM<T>& t) {
    Mat4<T> m(glm::mat3_cast(t.q()) * t.M());
    m[3] = Vec4<T>(t.v(), T(1));
    return m;
}
template <typename T>
Mat4<T> BasicVQM<T>::toMatrix() const {
    return vqm::toMatrix(*this);
}

// Polar decomposition of an affine matrix: L = U P, q = quat(U), M = U^T L (symmetric; negative
// definite when det L < 0, so a reflection lives in M). A singular L falls back to q = 1, M = L,
// which is still exact. Fails on a projective (bottom row != 0,0,0,1) or non-finite matrix.
template <typename T>
Result<BasicVQM<T>> fromMatrix(const Mat4<T>& affine);

// The canonical representative fromMatrix(toMatrix(t)): VQMs are not unique ([v, q p, R(p)^T M]
// is the same transform), so compare and interpolate canonical forms.
template <typename T>
BasicVQM<T> canonical(const BasicVQM<T>& t);

// True when the two transforms' matrices agree within tolerance * max(1, |entry|).
template <typename T>
bool approxEqual(const BasicVQM<T>& a, const BasicVQM<T>& b, T tolerance);

// ---------------------------------------------------------------------------------------------
// Interpolation (MATH.md 3.11): canonicalise both keys, lerp v, shortest-arc slerp q, and blend
// M linearly or in log space (log-Euclidean; per-axis elerp for diagonal keys). Log space needs
// both M non-singular with det of one sign; otherwise it fails and linear is the choice.
enum class ScaleBlend { linear, log };

template <typename T>
Result<BasicVQM<T>> interpolate(const BasicVQM<T>& a, const BasicVQM<T>& b, T t,
                                ScaleBlend blend = ScaleBlend::log);

// ---------------------------------------------------------------------------------------------
// Symmetric 3x3 helpers used by decomposition and interpolation.
namespace detail {

// Jacobi eigen-decomposition of a symmetric 3x3: A = V diag(w) V^T, columns of V unit.
template <typename T>
void symmetricEigen(const Mat3<T>& A, Vec3<T>& w, Mat3<T>& V) {
    Mat3<T> a = A;
    V = Mat3<T>(T(1));
    for (int sweep = 0; sweep < 64; ++sweep) {
        const T off = std::abs(a[1][0]) + std::abs(a[2][0]) + std::abs(a[2][1]);
        const T scale = std::abs(a[0][0]) + std::abs(a[1][1]) + std::abs(a[2][2]) + off;
        if (off <= std::numeric_limits<T>::epsilon() * T(1e-3) * scale || off == T(0)) break;
        for (int p = 0; p < 2; ++p) {
            for (int q = p + 1; q < 3; ++q) {
                const T apq = a[q][p];
                if (apq == T(0)) continue;
                const T theta = (a[q][q] - a[p][p]) / (T(2) * apq);
                const T sgn = theta >= T(0) ? T(1) : T(-1);
                const T t = sgn / (std::abs(theta) + std::sqrt(theta * theta + T(1)));
                const T c = T(1) / std::sqrt(t * t + T(1));
                const T s = t * c;
                // a <- J^T a J with the rotation J in the (p, q) plane.
                Mat3<T> J(T(1));
                J[p][p] = c;
                J[q][q] = c;
                J[q][p] = s;   // column q, row p
                J[p][q] = -s;  // column p, row q
                a = glm::transpose(J) * a * J;
                a[q][p] = a[p][q] = T(0);
                V = V * J;
            }
        }
    }
    w = Vec3<T>(a[0][0], a[1][1], a[2][2]);
}

// f(A) = V diag(f(w)) V^T for a symmetric A.
template <typename T, typename F>
Mat3<T> symmetricFunction(const Mat3<T>& A, F f) {
    Vec3<T> w;
    Mat3<T> V;
    symmetricEigen(A, w, V);
    return V * diagonal(Vec3<T>(f(w.x), f(w.y), f(w.z))) * glm::transpose(V);
}

// The rotation U of the polar decomposition L = U P, det U = +1; false when L is singular.
template <typename T>
bool polarRotation(const Mat3<T>& L, Mat3<T>& U) {
    const T d = glm::determinant(L);
    T norm = T(0);
    for (int c = 0; c < 3; ++c)
        norm = std::max(norm, std::abs(L[c][0]) + std::abs(L[c][1]) + std::abs(L[c][2]));
    if (!(norm > T(0))) return false;
    // Relative singularity: |det| tiny compared with the cube of the matrix's size.
    if (std::abs(d) <= T(64) * std::numeric_limits<T>::epsilon() * norm * norm * norm) return false;
    Mat3<T> X = d < T(0) ? -L : L;  // det X > 0, so the orthogonal factor is a proper rotation
    for (int it = 0; it < 100; ++it) {
        // Determinant-scaled Newton (Higham): converges fast even for badly scaled L.
        const T dx = std::abs(glm::determinant(X));
        const T gamma = std::cbrt(T(1) / dx);
        const Mat3<T> next = T(0.5) * (gamma * X + glm::transpose(glm::inverse(X)) / gamma);
        T change = T(0);
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) change = std::max(change, std::abs(next[c][r] - X[c][r]));
        X = next;
        if (change <= T(8) * std::numeric_limits<T>::epsilon()) break;
    }
    // One last unscaled step polishes orthogonality.
    U = T(0.5) * (X + glm::transpose(glm::inverse(X)));
    return true;
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Definitions.

template <typename T>
Result<Quat<T>> quatAxisAngle(const Vec3<T>& axis, T radians) {
    if (!detail::finite(axis) || !std::isfinite(radians))
        return makeError(Errc::non_finite, "rotation axis or angle is NaN or infinite");
    // Scale by the largest component first, as detail::normalizedRotation does: the squared
    // length of a tiny axis underflows to 0 and of a huge one overflows to inf (which made a
    // non-unit quaternion), though any non-zero finite axis names a direction.
    const T big = std::max({std::abs(axis.x), std::abs(axis.y), std::abs(axis.z)});
    if (!(big > T(0))) return makeError(Errc::invalid_argument, "rotation axis is zero");
    const Vec3<T> scaled = axis / big;
    return glm::angleAxis(radians, scaled / glm::length(scaled));
}

template <typename T>
bool BasicVQM<T>::isVQS(T tolerance) const {
    const T s = M_[0][0];
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            if (std::abs(M_[c][r] - (c == r ? s : T(0))) > tolerance * std::max(T(1), std::abs(s)))
                return false;
    return true;
}

template <typename T>
Result<Mat3<T>> normalMatrix(const BasicVQM<T>& t) {
    const T d = glm::determinant(t.M());
    if (!(std::abs(d) > T(0)) || !std::isfinite(d))
        return makeError(Errc::singular_matrix,
                         "scale matrix M is singular: normals have no transform");
    return glm::mat3_cast(t.q()) * glm::transpose(glm::inverse(t.M()));
}

template <typename T>
Result<Vec3<T>> transformNormal(const BasicVQM<T>& t, const Vec3<T>& n) {
    auto N = normalMatrix(t);
    if (!N) return N.error();
    const Vec3<T> m = *N * n;
    const T len = glm::length(m);
    if (!(len > T(0)) || !std::isfinite(len))
        return makeError(Errc::invalid_argument, "normal is zero or not finite");
    return m / len;
}

template <typename T>
Result<BasicVQM<T>> inverse(const BasicVQM<T>& t) {
    const Mat3<T>& M = t.M();
    T norm = T(0);
    for (int c = 0; c < 3; ++c)
        norm = std::max(norm, std::abs(M[c][0]) + std::abs(M[c][1]) + std::abs(M[c][2]));
    const T d = glm::determinant(M);
    if (!(std::abs(d) > std::numeric_limits<T>::epsilon() * norm * norm * norm) ||
        !std::isfinite(d))
        return makeError(Errc::singular_matrix,
                         "scale matrix M is singular: the transform has no inverse");
    const Mat3<T> R = glm::mat3_cast(t.q());
    const Mat3<T> Minv = glm::inverse(M);
    const Vec3<T> v = -(Minv * (glm::transpose(R) * t.v()));
    return BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, v, glm::conjugate(t.q()),
                       R * Minv * glm::transpose(R));
}

template <typename T>
Result<BasicVQM<T>> fromMatrix(const Mat4<T>& A) {
    if (!detail::finite(A))
        return makeError(Errc::non_finite, "matrix has a NaN or infinite entry");
    if (A[0][3] != T(0) || A[1][3] != T(0) || A[2][3] != T(0) || A[3][3] != T(1))
        return makeError(Errc::projective_matrix,
                         "matrix is projective (bottom row is not 0 0 0 1): a VQM is affine");
    const Mat3<T> L(A);
    const Vec3<T> v(A[3]);
    Mat3<T> U;
    if (!detail::polarRotation(L, U)) {
        // Singular L: any rotation is a valid U; the identity keeps M = L exact.
        return BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, v, Quat<T>(T(1), T(0), T(0), T(0)),
                           L);
    }
    const Quat<T> q = glm::normalize(glm::quat_cast(U));
    // M from the normalised q (not from U) so that R(q) M reproduces L to rounding.
    Mat3<T> M = glm::transpose(glm::mat3_cast(q)) * L;
    // M is symmetric in exact arithmetic; symmetrise away the rounding.
    M = T(0.5) * (M + glm::transpose(M));
    return BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, v, q, M);
}

template <typename T>
BasicVQM<T> canonical(const BasicVQM<T>& t) {
    // toMatrix of a valid VQM is affine and finite, so fromMatrix cannot fail here.
    BasicVQM<T> c = fromMatrix(toMatrix(t)).value();
    // Fix the double cover: pick the hemisphere w > 0 (or the first non-zero component > 0).
    const Quat<T>& q = c.q();
    const T lead = q.w != T(0) ? q.w : (q.x != T(0) ? q.x : (q.y != T(0) ? q.y : q.z));
    if (lead < T(0)) c = BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, c.v(), -q, c.M());
    return c;
}

template <typename T>
bool approxEqual(const BasicVQM<T>& a, const BasicVQM<T>& b, T tolerance) {
    const Mat4<T> ma = toMatrix(a), mb = toMatrix(b);
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 3; ++r) {
            const T ref = std::max(std::abs(ma[c][r]), std::abs(mb[c][r]));
            if (!(std::abs(ma[c][r] - mb[c][r]) <= tolerance * std::max(T(1), ref))) return false;
        }
    return true;
}

template <typename T>
Result<BasicVQM<T>> interpolate(const BasicVQM<T>& a, const BasicVQM<T>& b, T t, ScaleBlend blend) {
    if (!std::isfinite(t))
        return makeError(Errc::non_finite, "interpolation parameter is NaN or infinite");
    const BasicVQM<T> ca = canonical(a), cb = canonical(b);
    const Vec3<T> v = glm::mix(ca.v(), cb.v(), t);
    // glm::slerp(x, y, t) negates y when dot < 0: the shortest arc (MATH.md 1, GLM row).
    const Quat<T> q = glm::normalize(glm::slerp(ca.q(), cb.q(), t));
    Mat3<T> M;
    if (blend == ScaleBlend::linear) {
        M = (T(1) - t) * ca.M() + t * cb.M();
    } else {
        const T da = glm::determinant(ca.M()), db = glm::determinant(cb.M());
        if (!(da * db > T(0)))
            return makeError(
                Errc::invalid_argument,
                "log-space scale interpolation needs two non-singular scale matrices whose "
                "determinants have the same sign; use ScaleBlend::linear");
        // Canonical M is symmetric definite; for a reflection (det < 0) blend -M and keep the sign.
        const T sign = da < T(0) ? T(-1) : T(1);
        const auto log = [](T x) { return std::log(x); };
        const auto exp = [](T x) { return std::exp(x); };
        const Mat3<T> la = detail::symmetricFunction(sign * ca.M(), log);
        const Mat3<T> lb = detail::symmetricFunction(sign * cb.M(), log);
        M = sign * detail::symmetricFunction((T(1) - t) * la + t * lb, exp);
    }
    return BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, v, q, M);
}

}  // namespace vqm
