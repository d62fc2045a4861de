#include "vqm/skinning.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace vqm {
namespace {

template <typename U>
const unsigned char* bytesBegin(std::span<U> s) {
    return reinterpret_cast<const unsigned char*>(s.data());
}

// std::less gives a total order over unrelated pointers.
template <typename A, typename B>
bool overlaps(std::span<A> a, std::span<B> b) {
    if (a.empty() || b.empty()) return false;
    const auto* a0 = bytesBegin(a);
    const auto* b0 = bytesBegin(b);
    const auto* a1 = a0 + a.size_bytes();
    const auto* b1 = b0 + b.size_bytes();
    return std::less<const unsigned char*>{}(a0, b1) && std::less<const unsigned char*>{}(b0, a1);
}

// a * b without wrapping; false when the product does not fit.
bool mulFits(std::size_t a, std::size_t b, std::size_t& out) {
    if (a != 0 && b > std::numeric_limits<std::size_t>::max() / a) return false;
    out = a * b;
    return true;
}

Error sizeError(const char* name, std::size_t has, std::size_t wants) {
    return makeError(Errc::size_mismatch, std::string(name) + " holds " + std::to_string(has) +
                                              " entries, expected " + std::to_string(wants));
}

template <typename T>
Vec3<T> row3(const float (&r)[4]) {
    return Vec3<T>(T(r[0]), T(r[1]), T(r[2]));
}

// v / |v|, or zero for a zero vector (documented: no direction to keep, and no NaN).
template <typename T>
Vec3<T> normalizedOrZero(const Vec3<T>& v) {
    const T len = glm::length(v);
    return len > T(0) ? v / len : Vec3<T>(T(0));
}

template <typename T>
bool affine(const Mat4<T>& A) {
    return A[0][3] == T(0) && A[1][3] == T(0) && A[2][3] == T(0) && A[3][3] == T(1);
}

}  // namespace

Status SkinnedMeshView::validate(std::size_t jointCount) const {
    if (influencesPerVertex < 1 || influencesPerVertex > kMaxSkinInfluences)
        return makeError(Errc::invalid_argument,
                         "influences per vertex is " + std::to_string(influencesPerVertex) +
                             ", expected 1 to " + std::to_string(kMaxSkinInfluences));
    if (positions.size() != vertexCount)
        return sizeError("mesh positions", positions.size(), vertexCount);
    if (!normals.empty() && normals.size() != vertexCount)
        return sizeError("mesh normals", normals.size(), vertexCount);
    if (!tangents.empty() && tangents.size() != vertexCount)
        return sizeError("mesh tangents", tangents.size(), vertexCount);
    std::size_t slots = 0;
    if (!mulFits(vertexCount, influencesPerVertex, slots))
        return makeError(Errc::invalid_argument, "vertex count times influences overflows");
    if (joints.size() != slots) return sizeError("mesh joint indices", joints.size(), slots);
    if (weights.size() != slots) return sizeError("mesh weights", weights.size(), slots);
    for (std::size_t v = 0; v < vertexCount; ++v) {
        double sum = 0;
        for (std::uint32_t k = 0; k < influencesPerVertex; ++k) {
            const std::size_t s = v * influencesPerVertex + k;
            if (joints[s] >= jointCount)
                return makeError(Errc::index_out_of_range,
                                 "vertex " + std::to_string(v) + " names joint " +
                                     std::to_string(joints[s]) + ", but the skin has " +
                                     std::to_string(jointCount) + " joints");
            const float w = weights[s];
            if (!std::isfinite(w))
                return makeError(Errc::non_finite,
                                 "vertex " + std::to_string(v) + " has a NaN or infinite weight");
            if (w < 0.0f)
                return makeError(
                    Errc::invalid_argument,
                    "vertex " + std::to_string(v) + " has a negative weight " + std::to_string(w));
            sum += double(w);
        }
        if (!(sum > 0.0))
            return makeError(Errc::invalid_argument,
                             "vertex " + std::to_string(v) + " has all weights zero");
        // A float sum that overflows would turn every weight into 0 or NaN when divided.
        if (!std::isfinite(float(sum)))
            return makeError(Errc::non_finite, "vertex " + std::to_string(v) +
                                                   " has weights whose sum overflows a float");
    }
    return {};
}

template <typename T>
Result<SkinPaletteStd430> makeSkinPaletteEntry(const Mat4<T>& A) {
    if (!detail::finite(A))
        return makeError(Errc::non_finite, "joint matrix has a NaN or infinite entry");
    if (!affine(A))
        return makeError(Errc::projective_matrix,
                         "joint matrix is projective (bottom row is not 0 0 0 1)");
    const Mat3<T> L(A);
    const T det = glm::determinant(L);
    const T scale = glm::length(L[0]) * glm::length(L[1]) * glm::length(L[2]);
    // Singular (or numerically so): no inverse transpose; zero normal rows (see the header).
    Mat3<T> N(T(0));
    if (std::abs(det) > std::numeric_limits<T>::epsilon() * scale)
        N = glm::transpose(glm::inverse(L));
    SkinPaletteStd430 e{};
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            e.affine[r][c] = float(L[c][r]);
            e.normal[r][c] = float(N[c][r]);
        }
        e.affine[r][3] = float(A[3][r]);
        e.normal[r][3] = 0.0f;
    }
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
            if (!std::isfinite(e.affine[r][c]) || !std::isfinite(e.normal[r][c]))
                return makeError(Errc::non_finite,
                                 "joint matrix (or its inverse transpose) overflows a float");
    return e;
}

template <typename T>
Status validateInverseBindMatrices(std::span<const Mat4<T>> matrices) {
    for (std::size_t j = 0; j < matrices.size(); ++j) {
        const Mat4<T>& B = matrices[j];
        if (!detail::finite(B))
            return makeError(Errc::non_finite, "inverse bind matrix of joint " + std::to_string(j) +
                                                   " has a NaN or infinite entry");
        if (!affine(B))
            return makeError(Errc::projective_matrix,
                             "inverse bind matrix of joint " + std::to_string(j) +
                                 " is projective (bottom row is not 0 0 0 1)");
    }
    return {};
}

template <typename T>
Status makeSkinPalette(std::span<const BasicVQM<T>> jointGlobals,
                       std::span<const Mat4<T>> inverseBindMatrices, std::size_t instances,
                       std::span<SkinPaletteStd430> out) {
    const std::size_t J = inverseBindMatrices.size();
    std::size_t n = 0;
    if (!mulFits(J, instances, n))
        return makeError(Errc::invalid_argument, "joint count times instances overflows");
    if (jointGlobals.size() != n) return sizeError("joint globals", jointGlobals.size(), n);
    if (out.size() != n) return sizeError("palette", out.size(), n);
    if (auto st = validateInverseBindMatrices(inverseBindMatrices); !st) return st;
    // Validate everything before writing anything: `out` stays untouched on failure.
    for (int pass = 0; pass < 2; ++pass) {
        for (std::size_t i = 0; i < instances; ++i) {
            for (std::size_t j = 0; j < J; ++j) {
                auto e = makeSkinPaletteEntry<T>(toMatrix(jointGlobals[i * J + j]) *
                                                 inverseBindMatrices[j]);
                if (!e)
                    return makeError(e.error().code, "joint " + std::to_string(j) +
                                                         " of instance " + std::to_string(i) +
                                                         ": " + e.error().message);
                if (pass == 1) out[i * J + j] = *e;
            }
        }
    }
    return {};
}

namespace {

// Every check of validate() but the palette's.
template <typename T>
Status validateWithoutPalette(const SkinningJob<T>& job) {
    const SkinnedMeshView& mesh = job.mesh;
    const std::size_t jointCount = job.jointCount, instances = job.instances;
    const std::span<glm::vec3> positions = job.positions, normals = job.normals;
    const std::span<glm::vec4> tangents = job.tangents;
    if (job.method != SkinningMethod::linear && job.method != SkinningMethod::dualQuaternion)
        return makeError(Errc::invalid_argument,
                         "unknown skinning method " + std::to_string(int(job.method)));
    if (auto s = mesh.validate(jointCount); !s) return s;
    std::size_t nOut = 0;
    if (!mulFits(mesh.vertexCount, instances, nOut))
        return makeError(Errc::invalid_argument, "instances times vertices overflows");
    if (positions.size() != nOut) return sizeError("output positions", positions.size(), nOut);
    if (!normals.empty()) {
        if (mesh.normals.empty() && nOut != 0)
            return makeError(Errc::invalid_argument,
                             "normal output given, but the mesh has no normals");
        if (normals.size() != nOut) return sizeError("output normals", normals.size(), nOut);
    }
    if (!tangents.empty()) {
        if (mesh.tangents.empty() && nOut != 0)
            return makeError(Errc::invalid_argument,
                             "tangent output given, but the mesh has no tangents");
        if (tangents.size() != nOut) return sizeError("output tangents", tangents.size(), nOut);
    }
    const auto inputOverlap = [&](auto out) {
        return overlaps(out, mesh.positions) || overlaps(out, mesh.normals) ||
               overlaps(out, mesh.tangents) || overlaps(out, mesh.joints) ||
               overlaps(out, mesh.weights);
    };
    if (inputOverlap(positions) || inputOverlap(normals) || inputOverlap(tangents))
        return makeError(Errc::invalid_argument, "an output overlaps the mesh");
    if (overlaps(positions, normals) || overlaps(positions, tangents) ||
        overlaps(normals, tangents))
        return makeError(Errc::invalid_argument, "skinning outputs overlap one another");
    return {};
}

template <typename T>
Status validateHostPalette(const SkinningJob<T>& job) {
    if (!job.jointGlobals.empty() || !job.inverseBindMatrices.empty())
        return makeError(Errc::invalid_argument,
                         "give either a palette or joint globals with inverse binds, not both");
    if (auto s = validateWithoutPalette(job); !s) return s;
    std::size_t nPalette = 0;
    if (!mulFits(job.jointCount, job.instances, nPalette))
        return makeError(Errc::invalid_argument, "instances times joints overflows");
    if (job.palette.size() != nPalette) return sizeError("palette", job.palette.size(), nPalette);
    if (overlaps(job.positions, job.palette) || overlaps(job.normals, job.palette) ||
        overlaps(job.tangents, job.palette))
        return makeError(Errc::invalid_argument, "an output overlaps the palette");
    return {};
}

template <typename T>
Status validateGlobals(const SkinningJob<T>& job) {
    if (job.inverseBindMatrices.size() != job.jointCount)
        return makeError(Errc::size_mismatch, "inverse bind matrices hold " +
                                                  std::to_string(job.inverseBindMatrices.size()) +
                                                  " entries, expected " +
                                                  std::to_string(job.jointCount));
    if (auto s = validateInverseBindMatrices<T>(job.inverseBindMatrices); !s) return s;
    std::size_t n = 0;
    if (!mulFits(job.jointCount, job.instances, n))
        return makeError(Errc::invalid_argument, "joint count times instances overflows");
    if (job.jointGlobals.size() != n)
        return makeError(Errc::size_mismatch, "joint globals hold " +
                                                  std::to_string(job.jointGlobals.size()) +
                                                  " entries, expected " + std::to_string(n));
    if (auto s = validateFinite<T>(job.jointGlobals, job.jointCount, "joint", "joint global"); !s)
        return s;
    return validateWithoutPalette(job);
}

// The skinning itself, from a validated job and its palette.
template <typename T>
void skinWith(const SkinningJob<T>& job, std::span<const SkinPaletteStd430> palette) {
    const SkinnedMeshView& mesh = job.mesh;
    const std::size_t jointCount = job.jointCount, instances = job.instances;
    const std::span<glm::vec3> positions = job.positions, normals = job.normals;
    const std::span<glm::vec4> tangents = job.tangents;
    const std::size_t V = mesh.vertexCount;
    const std::uint32_t K = mesh.influencesPerVertex;
    const bool doNormals = !normals.empty();
    const bool doTangents = !tangents.empty();
    for (std::size_t i = 0; i < instances; ++i) {
        const SkinPaletteStd430* pal = palette.data() + i * jointCount;
        for (std::size_t v = 0; v < V; ++v) {
            T sum = T(0);
            for (std::uint32_t k = 0; k < K; ++k) sum += T(mesh.weights[v * K + k]);
            // Blended rows: A = sum w A_j (3x4), N = sum w N_j (3x3), weights over their sum.
            Vec4<T> a[3] = {Vec4<T>(T(0)), Vec4<T>(T(0)), Vec4<T>(T(0))};
            Vec3<T> nr[3] = {Vec3<T>(T(0)), Vec3<T>(T(0)), Vec3<T>(T(0))};
            for (std::uint32_t k = 0; k < K; ++k) {
                const T w = T(mesh.weights[v * K + k]) / sum;
                if (w == T(0)) continue;
                const SkinPaletteStd430& e = pal[mesh.joints[v * K + k]];
                for (int r = 0; r < 3; ++r) {
                    a[r] += w * Vec4<T>(T(e.affine[r][0]), T(e.affine[r][1]), T(e.affine[r][2]),
                                        T(e.affine[r][3]));
                    nr[r] += w * row3<T>(e.normal[r]);
                }
            }
            const std::size_t o = i * V + v;
            const Vec4<T> p(Vec3<T>(mesh.positions[v]), T(1));
            positions[o] = glm::vec3(float(glm::dot(a[0], p)), float(glm::dot(a[1], p)),
                                     float(glm::dot(a[2], p)));
            if (doNormals) {
                const Vec3<T> n(mesh.normals[v]);
                const Vec3<T> s(glm::dot(nr[0], n), glm::dot(nr[1], n), glm::dot(nr[2], n));
                normals[o] = glm::vec3(normalizedOrZero(s));
            }
            if (doTangents) {
                const Vec3<T> t(mesh.tangents[v]);
                const Vec3<T> s(glm::dot(Vec3<T>(a[0]), t), glm::dot(Vec3<T>(a[1]), t),
                                glm::dot(Vec3<T>(a[2]), t));
                tangents[o] = glm::vec4(glm::vec3(normalizedOrZero(s)), mesh.tangents[v].w);
            }
        }
    }
}

// A palette entry as dual-quaternion skinning blends it: the unit dual quaternion of its rigid
// part [v, q] (real q, dual (1/2)(0, v) q) and its M, from fromMatrix of the entry's affine.
template <typename T>
struct DualQuaternionJoint {
    Quat<T> real, dual;
    Mat3<T> M;
};

template <typename T>
DualQuaternionJoint<T> dualQuaternionJoint(const SkinPaletteStd430& e) {
    Mat4<T> A(T(1));
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) A[c][r] = T(e.affine[r][c]);
    // The palette is finite and affine (makeSkinPaletteEntry, or validated), so this succeeds.
    const Result<BasicVQM<T>> t = fromMatrix(A);
    const BasicVQM<T> j = t ? *t : BasicVQM<T>();
    const Quat<T> pureV(T(0), j.v().x, j.v().y, j.v().z);
    return {j.q(), T(0.5) * (pureV * j.q()), j.M()};
}

// det(M) M^-T without a division: the cofactor matrix, defined for a singular M too.
template <typename T>
Mat3<T> cofactor(const Mat3<T>& m) {
    Mat3<T> c;
    c[0] = glm::cross(m[1], m[2]);
    c[1] = glm::cross(m[2], m[0]);
    c[2] = glm::cross(m[0], m[1]);
    return c;
}

// Dual-quaternion skinning (the header's formulas) of a validated job from its palette.
template <typename T>
void skinDualQuaternion(const SkinningJob<T>& job, std::span<const SkinPaletteStd430> palette) {
    const SkinnedMeshView& mesh = job.mesh;
    const std::size_t J = job.jointCount, V = mesh.vertexCount;
    const std::uint32_t K = mesh.influencesPerVertex;
    std::vector<DualQuaternionJoint<T>> joints(J);
    for (std::size_t i = 0; i < job.instances; ++i) {
        for (std::size_t j = 0; j < J; ++j) joints[j] = dualQuaternionJoint<T>(palette[i * J + j]);
        for (std::size_t v = 0; v < V; ++v) {
            const float* w = mesh.weights.data() + v * K;
            const std::uint32_t* jv = mesh.joints.data() + v * K;
            T sum = T(0);
            std::uint32_t first = 0;
            for (std::uint32_t k = 0; k < K; ++k) {
                sum += T(w[k]);
                if (w[k] > w[first]) first = k;
            }
            const Quat<T> pivot = joints[jv[first]].real;
            Quat<T> real(T(0), T(0), T(0), T(0)), dual(T(0), T(0), T(0), T(0));
            Mat3<T> M(T(0));
            for (std::uint32_t k = 0; k < K; ++k) {
                if (w[k] == 0.0f) continue;
                const DualQuaternionJoint<T>& d = joints[jv[k]];
                const T wk = T(w[k]) / sum;
                const T signed_ = glm::dot(d.real, pivot) < T(0) ? -wk : wk;
                real = real + signed_ * d.real;
                dual = dual + signed_ * d.dual;
                M += wk * d.M;
            }
            const T norm = glm::length(real);
            const Quat<T> q = real / norm;
            const Quat<T> tq = (dual / norm) * glm::conjugate(q);  // (0, v/2) for a unit blend
            const Vec3<T> t(T(2) * tq.x, T(2) * tq.y, T(2) * tq.z);
            const Mat3<T> R = glm::mat3_cast(q);
            const std::size_t o = i * V + v;
            job.positions[o] = glm::vec3(R * (M * Vec3<T>(mesh.positions[v])) + t);
            if (!job.normals.empty()) {
                const T sign = glm::determinant(M) < T(0) ? T(-1) : T(1);
                job.normals[o] = glm::vec3(
                    normalizedOrZero(R * (sign * (cofactor(M) * Vec3<T>(mesh.normals[v])))));
            }
            if (!job.tangents.empty()) {
                const Vec3<T> s = R * (M * Vec3<T>(mesh.tangents[v]));
                job.tangents[o] = glm::vec4(glm::vec3(normalizedOrZero(s)), mesh.tangents[v].w);
            }
        }
    }
}

// The skinning of a validated job by its method.
template <typename T>
void skinBy(const SkinningJob<T>& job, std::span<const SkinPaletteStd430> palette) {
    if (job.method == SkinningMethod::dualQuaternion)
        skinDualQuaternion(job, palette);
    else
        skinWith(job, palette);
}

}  // namespace

template <typename T>
Status validateFinite(std::span<const BasicVQM<T>> transforms, std::size_t perInstance,
                      const char* element, const char* what) {
    for (std::size_t e = 0; e < transforms.size(); ++e) {
        const BasicVQM<T>& g = transforms[e];
        if (!detail::finite(g.v()) || !detail::finite(g.q()) || !detail::finite(g.M()))
            return makeError(Errc::non_finite,
                             std::string(element) + " " + std::to_string(e % perInstance) +
                                 " of instance " + std::to_string(e / perInstance) + ": " + what +
                                 " has a NaN or infinite entry");
    }
    return {};
}

template <typename T>
Status SkinningJob<T>::validate() const {
    return paletteFromGlobals() ? validateGlobals(*this) : validateHostPalette(*this);
}

template <typename T>
Status SkinningJob<T>::run() const {
    if (auto s = validate(); !s) return s;
    if (!paletteFromGlobals()) {
        skinBy(*this, palette);
        return {};
    }
    std::vector<SkinPaletteStd430> made(jointCount * instances);
    if (auto s = makeSkinPalette<T>(jointGlobals, inverseBindMatrices, instances, made); !s)
        return s;
    skinBy(*this, std::span<const SkinPaletteStd430>(made));
    return {};
}

template Result<SkinPaletteStd430> makeSkinPaletteEntry<float>(const Mat4<float>&);
template Result<SkinPaletteStd430> makeSkinPaletteEntry<double>(const Mat4<double>&);
template Status validateInverseBindMatrices<float>(std::span<const Mat4<float>>);
template Status validateInverseBindMatrices<double>(std::span<const Mat4<double>>);
template Status makeSkinPalette<float>(std::span<const BasicVQM<float>>,
                                       std::span<const Mat4<float>>, std::size_t,
                                       std::span<SkinPaletteStd430>);
template Status makeSkinPalette<double>(std::span<const BasicVQM<double>>,
                                        std::span<const Mat4<double>>, std::size_t,
                                        std::span<SkinPaletteStd430>);
template Status validateFinite<float>(std::span<const BasicVQM<float>>, std::size_t, const char*,
                                      const char*);
template Status validateFinite<double>(std::span<const BasicVQM<double>>, std::size_t, const char*,
                                       const char*);
template struct SkinningJob<float>;
template struct SkinningJob<double>;

}  // namespace vqm
