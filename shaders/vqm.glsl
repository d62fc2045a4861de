// Quaternion and VQM functions shared by every vqm compute shader. Each function mirrors the C++
// in vqm/include/vqm/vqm.hpp (and the GLM code it calls) operation for operation, in the same
// order, so that a GPU result differs from the CPU reference by float rounding alone.
//
// Conventions (MATH.md 2): Hamilton quaternions held as vec4 (x, y, z, w) -- the order of
// vqm::gpu::VQMStd430::q, NOT GLM's constructor order (w, x, y, z); column vectors; mat3 is
// column-major (m[col][row]) as in GLM.
#ifndef VQM_GLSL
#define VQM_GLSL

// std430 mirror of vqm::gpu::VQMStd430 (vqm/include/vqm/std430.hpp), 80 bytes.
struct VQM {
    vec4 v;     // offset  0: translation, w = 0 (the paper's pure quaternion)
    vec4 q;     // offset 16: unit quaternion (x, y, z, w)
    vec4 M[3];  // offset 32: scale/shear columns, w unused
};

// std430 mirror of vqm::gpu::AffineStd430, 48 bytes: the rows of [R M | v] (MATH.md 3.7), so a
// point is three dot products.
struct Affine {
    vec4 rows[3];  // offset 0
};

mat3 vqmM(VQM t) { return mat3(t.M[0].xyz, t.M[1].xyz, t.M[2].xyz); }

// GLM's qua * vec3 (glm/detail/type_quat.inl): v + 2 (w (u x v) + u x (u x v)), u = q.xyz.
// Equals R(q) v for a unit q (MATH.md 2).
vec3 quatRotate(vec4 q, vec3 v) {
    vec3 QuatVector = q.xyz;
    vec3 uv = cross(QuatVector, v);
    vec3 uuv = cross(QuatVector, uv);
    return v + ((uv * q.w) + uuv) * 2.0;
}

// GLM's qua * qua (Hamilton product p q), components in GLM's order of evaluation.
vec4 quatMul(vec4 p, vec4 q) {
    vec4 r;
    r.w = p.w * q.w - p.x * q.x - p.y * q.y - p.z * q.z;
    r.x = p.w * q.x + p.x * q.w + p.y * q.z - p.z * q.y;
    r.y = p.w * q.y + p.y * q.w + p.z * q.x - p.x * q.z;
    r.z = p.w * q.z + p.z * q.w + p.x * q.y - p.y * q.x;
    return r;
}

// glm::normalize(qua): a zero quaternion becomes the identity rather than NaN.
vec4 quatNormalize(vec4 q) {
    float len = length(q);
    if (len <= 0.0) return vec4(0.0, 0.0, 0.0, 1.0);
    float oneOverLen = 1.0 / len;
    return q * oneOverLen;
}

// glm::mat3_cast(q) (glm/gtc/quaternion.inl): the rotation matrix R(q) of a unit q.
mat3 quatToMat3(vec4 q) {
    float qxx = q.x * q.x;
    float qyy = q.y * q.y;
    float qzz = q.z * q.z;
    float qxz = q.x * q.z;
    float qxy = q.x * q.y;
    float qyz = q.y * q.z;
    float qwx = q.w * q.x;
    float qwy = q.w * q.y;
    float qwz = q.w * q.z;
    mat3 R;
    R[0][0] = 1.0 - 2.0 * (qyy + qzz);
    R[0][1] = 2.0 * (qxy + qwz);
    R[0][2] = 2.0 * (qxz - qwy);
    R[1][0] = 2.0 * (qxy - qwz);
    R[1][1] = 1.0 - 2.0 * (qxx + qzz);
    R[1][2] = 2.0 * (qyz + qwx);
    R[2][0] = 2.0 * (qxz + qwy);
    R[2][1] = 2.0 * (qyz - qwx);
    R[2][2] = 1.0 - 2.0 * (qxx + qyy);
    return R;
}

// vqm::transformPoint, formula (1): T(r) = q (M r) q^-1 + v (MATH.md 3.2).
vec3 transformPoint(VQM t, vec3 p) { return quatRotate(t.q, vqmM(t) * p) + t.v.xyz; }

// vqm::transformVector: a direction, no translation.
vec3 transformVector(VQM t, vec3 d) { return quatRotate(t.q, vqmM(t) * d); }

// The same map through the host-computed affine [R M | v] (vqm::gpu::packAffine).
vec3 affineTransformPoint(Affine a, vec3 p) {
    vec4 h = vec4(p, 1.0);
    return vec3(dot(a.rows[0], h), dot(a.rows[1], h), dot(a.rows[2], h));
}

// vqm::compose(parent, child), the exact group law of MATH.md 3.5:
// v = parent(child.v), q = normalize(qp qc), M = Rc^T Mp Rc Mc.
VQM compose(VQM parent, VQM child) {
    mat3 Rc = quatToMat3(child.q);
    mat3 M = transpose(Rc) * (vqmM(parent) * (Rc * vqmM(child)));
    VQM r;
    r.v = vec4(transformPoint(parent, child.v.xyz), 0.0);
    r.q = quatNormalize(quatMul(parent.q, child.q));
    r.M[0] = vec4(M[0], 0.0);
    r.M[1] = vec4(M[1], 0.0);
    r.M[2] = vec4(M[2], 0.0);
    return r;
}

// vqm::normalMatrix: R M^-T (MATH.md 3.10). The caller guarantees det M != 0; the jobs compute
// this once on the host instead, where a singular M is reported as an error.
mat3 normalMatrix(VQM t) { return quatToMat3(t.q) * transpose(inverse(vqmM(t))); }

// The renormalised normal N n / |N n| of vqm::TransformPointsJob (a zero normal gives NaN, as on
// the CPU).
vec3 transformNormal(mat3 N, vec3 n) {
    vec3 m = N * n;
    return m / length(m);
}

#endif  // VQM_GLSL
