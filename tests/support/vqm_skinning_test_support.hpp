// Shared skinning test inputs and the double-precision 4x4 oracle, straight from the glTF 2.0
// formulas (Skins): jointMatrix = global * inverseBind, skinned = sum_k w_k / sum(w) *
// jointMatrix_k * position. Used by test_skinning (CPU reference) and test_gpu_skinning.
#pragma once

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vqm/skinning.hpp"
#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {

// A mesh in bind space that owns its arrays; view() lends them to a job.
struct TestSkinMesh {
    std::size_t vertexCount = 0;
    std::uint32_t influences = 4;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<glm::vec4> tangents;
    std::vector<std::uint32_t> joints;
    std::vector<float> weights;

    SkinnedMeshView view() const {
        return {vertexCount, positions, normals, tangents, influences, joints, weights};
    }
};

// Random positions in [-2, 2]^3, unit normals, unit tangents perpendicular to them (w = +-1),
// joints uniform in [0, jointCount), weights in [0, 1] (about a quarter zero, never all zero)
// that are deliberately not normalised.
inline TestSkinMesh randomSkinMesh(Random& rng, std::size_t vertexCount, std::uint32_t influences,
                                   std::size_t jointCount) {
    TestSkinMesh m;
    m.vertexCount = vertexCount;
    m.influences = influences;
    for (std::size_t v = 0; v < vertexCount; ++v) {
        m.positions.push_back(glm::vec3(rng.vec(-2, 2)));
        Vec3<double> n;
        do n = rng.vec(-1, 1);
        while (glm::length(n) < 0.1);
        n = glm::normalize(n);
        Vec3<double> t;
        do t = glm::cross(n, rng.vec(-1, 1));
        while (glm::length(t) < 0.1);
        m.normals.push_back(glm::vec3(n));
        m.tangents.push_back(
            glm::vec4(glm::vec3(glm::normalize(t)), rng.integer(0, 1) ? 1.f : -1.f));
        for (std::uint32_t k = 0; k < influences; ++k) {
            m.joints.push_back(std::uint32_t(rng.integer(0, int(jointCount) - 1)));
            const bool zero = k > 0 && rng.uniform(0, 1) < 0.25;
            m.weights.push_back(zero ? 0.f : float(rng.uniform(0.05, 1.0)));
        }
    }
    return m;
}

// A random pose of `instances` x `jointCount` joint globals (general M with either sign of det,
// or diagonal non-uniform scale, alternately) and jointCount inverse bind matrices, every value
// already rounded to T so that the oracle sees exactly the job's inputs.
template <typename T>
struct TestSkinPose {
    std::vector<BasicVQM<T>> globals;
    std::vector<Mat4<T>> inverseBinds;
};

template <typename T>
TestSkinPose<T> randomSkinPose(Random& rng, std::size_t jointCount, std::size_t instances) {
    TestSkinPose<T> p;
    for (std::size_t j = 0; j < jointCount; ++j) {
        const VQMd b = rng.vqm(j % 2 == 1);
        p.inverseBinds.push_back(Mat4<T>(oracleMatrix(b)));
    }
    for (std::size_t i = 0; i < instances * jointCount; ++i)
        p.globals.push_back(rng.vqm(i % 3 != 0).template cast<T>());
    return p;
}

// The oracle's joint matrix, global * inverseBind, in double from the T inputs.
template <typename T>
glm::dmat4 oracleJointMatrix(const BasicVQM<T>& global, const Mat4<T>& inverseBind) {
    return oracleMatrix(Vec3<double>(global.v()), Quat<double>(global.q()),
                        Mat3<double>(global.M())) *
           glm::dmat4(inverseBind);
}

// The inverse of an affine 4x4 with its bottom row set back to exactly (0, 0, 0, 1) (glm::inverse
// leaves rounding there, which fromMatrix refuses as projective).
template <typename T>
Mat4<T> affineInverse(const Mat4<T>& a) {
    Mat4<T> r = glm::inverse(a);
    r[0][3] = r[1][3] = r[2][3] = T(0);
    r[3][3] = T(1);
    return r;
}

// Entrywise |A|.
inline glm::dmat4 absMatrix(const glm::dmat4& a) {
    glm::dmat4 r;
    for (int c = 0; c < 4; ++c)
        for (int k = 0; k < 4; ++k) r[c][k] = std::abs(a[c][k]);
    return r;
}

// One skinned vertex by the oracle, with the error bounds a float implementation should meet.
struct OracleVertex {
    Vec3<double> position, normal, tangent;
    // Float error analysis: each palette entry is rounded once (eps/2 relative) and every product
    // and sum in toMatrix, global * inverseBind, the blend and the dot products adds at most a
    // few eps relative to the sum of the absolute values of its terms, so the error of a position
    // coordinate is below c * eps * sum_k w_k (|G_k| |B_k| |(p, 1)|)_row (c = 64 covers <= 8
    // influences with headroom). Normals add the inverse's condition number (|L| |L^-1|); unit
    // results are bounded by that absolute error over the length before normalisation.
    double positionTol = 0, normalTol = 0, tangentTol = 0;
};

template <typename T>
OracleVertex oracleSkinVertex(const TestSkinMesh& mesh, std::size_t v, const TestSkinPose<T>& pose,
                              std::size_t instance) {
    const std::size_t J = pose.inverseBinds.size();
    const std::uint32_t K = mesh.influences;
    double sum = 0;
    for (std::uint32_t k = 0; k < K; ++k) sum += mesh.weights[v * K + k];
    glm::dmat4 blended(0.0);
    glm::dmat3 blendedN(0.0);
    glm::dvec4 magP(0.0);
    glm::dvec3 magN(0.0), magT(0.0);
    const glm::dvec4 p(Vec3<double>(mesh.positions[v]), 1.0);
    const Vec3<double> n(mesh.normals.empty() ? glm::vec3(0) : mesh.normals[v]);
    const Vec3<double> t(mesh.tangents.empty() ? glm::vec3(0) : glm::vec3(mesh.tangents[v]));
    for (std::uint32_t k = 0; k < K; ++k) {
        const double w = mesh.weights[v * K + k] / sum;
        const std::uint32_t j = mesh.joints[v * K + k];
        const BasicVQM<T>& g = pose.globals[instance * J + j];
        const glm::dmat4 G =
            oracleMatrix(Vec3<double>(g.v()), Quat<double>(g.q()), Mat3<double>(g.M()));
        const glm::dmat4 B(pose.inverseBinds[j]);
        const glm::dmat4 A = G * B;
        blended += w * A;
        const glm::dmat3 L(A);
        const glm::dmat3 N = glm::transpose(glm::inverse(L));
        blendedN += w * N;
        const glm::dmat4 absGB = absMatrix(G) * absMatrix(B);
        magP += w * (absGB * glm::abs(p));
        double l2 = 0, n2 = 0;  // Frobenius condition number |L| |L^-1|
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) {
                l2 += L[c][r] * L[c][r];
                n2 += N[c][r] * N[c][r];
            }
        const double cond = std::sqrt(l2 * n2);
        magN += w * (1.0 + cond) * (glm::dmat3(absMatrix(glm::dmat4(N))) * glm::abs(n));
        magT += w * (glm::dmat3(absGB) * glm::abs(t));
    }
    OracleVertex o;
    o.position = Vec3<double>(blended * p);
    const Vec3<double> sn = blendedN * n;
    const Vec3<double> st = glm::dmat3(blended) * t;
    o.normal = glm::normalize(sn);
    o.tangent = glm::normalize(st);
    const double c = 64.0 * double(FLT_EPSILON);
    o.positionTol = c * std::max({magP.x, magP.y, magP.z});
    o.normalTol = c * std::max({magN.x, magN.y, magN.z}) / glm::length(sn);
    o.tangentTol = c * std::max({magT.x, magT.y, magT.z}) / glm::length(st);
    return o;
}

}  // namespace vqm::test
