#include "vqm/std430.hpp"

namespace vqm::gpu {

VQMStd430 pack(const VQM& t) {
    VQMStd430 g{};
    g.v[0] = t.v().x;
    g.v[1] = t.v().y;
    g.v[2] = t.v().z;
    g.v[3] = 0.0f;
    g.q[0] = t.q().x;
    g.q[1] = t.q().y;
    g.q[2] = t.q().z;
    g.q[3] = t.q().w;
    for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) g.M[c][r] = t.M()[c][r];
        g.M[c][3] = 0.0f;
    }
    return g;
}

Result<VQM> unpack(const VQMStd430& g) {
    Mat3<float> M;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) M[c][r] = g.M[c][r];
    return VQM::make(Vec3<float>(g.v[0], g.v[1], g.v[2]), quatWXYZ(g.q[3], g.q[0], g.q[1], g.q[2]),
                     M);
}

AffineStd430 packAffine(const VQM& t) {
    const Mat4<float> m = toMatrix(t);
    AffineStd430 a{};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) a.rows[r][c] = m[c][r];
    return a;
}

}  // namespace vqm::gpu
