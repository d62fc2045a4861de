// The tutorial's own algebra (Zaldivar 2016, "VQM Algebraic Structure"), kept literally so that
// tests can check what holds and what does not (MATH.md 3.3, errata E7, E8, E12).
//
// These operate on raw triples [v, q, M]: the sum of two VQMs is not a transform of points
// (erratum E12), and its q need not be a unit quaternion, so a Triple is not a BasicVQM.
#pragma once

#include "vqm/vqm.hpp"

namespace vqm::paper {

template <typename T>
struct Triple {
    Vec3<T> v{T(0)};
    Quat<T> q{T(1), T(0), T(0), T(0)};
    Mat3<T> M{T(1)};
};

template <typename T>
Triple<T> triple(const BasicVQM<T>& t) {
    return Triple<T>{t.v(), t.q(), t.M()};
}

// Addition [v1 + v2, q1 + q2, M1 + M2] and scalar multiplication [cv, cq, cM] of triples.
template <typename T>
Triple<T> operator+(const Triple<T>& a, const Triple<T>& b) {
    return Triple<T>{a.v + b.v, a.q + b.q, a.M + b.M};
}
template <typename T>
Triple<T> operator*(T c, const Triple<T>& a) {
    return Triple<T>{c * a.v, c * a.q, c * a.M};
}

// Formula (1) on a raw triple with the true inverse q^-1 = conj(q) / |q|^2, so it is defined
// for any non-zero q: q (M r) q^-1 + v.
template <typename T>
Vec3<T> apply(const Triple<T>& t, const Vec3<T>& r) {
    const Quat<T> p(T(0), t.M * r);
    const Quat<T> out = t.q * p * glm::inverse(t.q);
    return Vec3<T>(out.x, out.y, out.z) + t.v;
}

// A column of a 4x4 "homogeneous quaternion matrix" read as a quaternion in the paper's
// (x, y, z, s) layout, and back.
template <typename T>
Quat<T> columnAsQuat(const Vec4<T>& c) {
    return quatWXYZ(c.w, c.x, c.y, c.z);
}
template <typename T>
Vec4<T> quatAsColumn(const Quat<T>& q) {
    return Vec4<T>(q.x, q.y, q.z, q.w);
}

// q . M = (q m_i): each column multiplied on the left by q.
template <typename T>
Mat4<T> mul(const Quat<T>& q, const Mat4<T>& M) {
    Mat4<T> out;
    for (int i = 0; i < 4; ++i) out[i] = quatAsColumn(q * columnAsQuat(M[i]));
    return out;
}
// M . q = (m_i q): each column multiplied on the right by q.
template <typename T>
Mat4<T> mul(const Mat4<T>& M, const Quat<T>& q) {
    Mat4<T> out;
    for (int i = 0; i < 4; ++i) out[i] = quatAsColumn(columnAsQuat(M[i]) * q);
    return out;
}
// q . M . q^-1, which equals blockdiag(R(q), 1) M: a left rotation, not R M R^T (erratum E6).
template <typename T>
Mat4<T> conjugate(const Quat<T>& q, const Mat4<T>& M) {
    return mul(mul(q, M), glm::inverse(q));
}

// The tutorial's 4x4 form of a 3x3 scale matrix: blockdiag(M, 1) in the (x, y, z, s) layout.
template <typename T>
Mat4<T> homogeneous(const Mat3<T>& M) {
    return Mat4<T>(M);
}

// Formula (2) as printed: T2 T1 = [T2 v1, q2 q1, (q2.M2.q2^-1)(q1.M1.q1^-1)] = [.., .., R2 M2 R1
// M1]. WRONG as a composition: formula (1) then rotates by q2 q1 twice (erratum E8). Kept for
// tests.
template <typename T>
Triple<T> formula2(const BasicVQM<T>& parent, const BasicVQM<T>& child) {
    const Mat3<T> Ms = Mat3<T>(conjugate(parent.q(), homogeneous(parent.M()))) *
                       Mat3<T>(conjugate(child.q(), homogeneous(child.M())));
    return Triple<T>{transformPoint(parent, child.v()), parent.q() * child.q(), Ms};
}

// "Multiplication on T" as printed: T1 T2 = [q2(M2 v1)q2^-1 + v2, q2 q1,
// (q1^-1.M2.q1)(q1^-1.M1.q1)]. Its matrix part equals R1^T M2 R1^T M1, which is wrong (erratum E7).
// Kept for tests.
template <typename T>
Triple<T> multiplicationOnT(const BasicVQM<T>& t1, const BasicVQM<T>& t2) {
    const Quat<T> i1 = glm::inverse(t1.q());
    const Mat3<T> a = Mat3<T>(mul(mul(i1, homogeneous(t2.M())), t1.q()));
    const Mat3<T> b = Mat3<T>(mul(mul(i1, homogeneous(t1.M())), t1.q()));
    return Triple<T>{transformPoint(t2, t1.v()), t2.q() * t1.q(), a * b};
}

// The correct law written in the paper's notation (MATH.md 3.5, as RTM transcribes
// Aristidou & Li): M = (q1^-1.M2.q1)(q1.M1.q1^-1). Equal to compose(parent, child).M().
template <typename T>
Mat3<T> correctLawInPaperNotation(const BasicVQM<T>& parent, const BasicVQM<T>& child) {
    const Quat<T> q1 = child.q();
    return Mat3<T>(mul(mul(glm::inverse(q1), homogeneous(parent.M())), q1)) *
           Mat3<T>(conjugate(q1, homogeneous(child.M())));
}

}  // namespace vqm::paper
