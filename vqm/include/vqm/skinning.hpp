// Linear blend skinning (glTF 2.0, Skins): the joint palette, the skinning job description and its
// CPU reference, which the GPU back end (host/gpu/include/vqm/gpu/skinning.hpp) is tested against.
//
// The joint matrix of joint j is global(j) * inverseBind(j); the transform of the skinned mesh's
// own node is ignored, as the glTF specification requires, so skinned output is in the space of
// the joint globals (scene space). A palette entry holds that matrix as a 3x4 affine and, for
// normals, the inverse transpose of its 3x3 part. Every vertex blends the entries of its joints
// with its weights divided by their sum:
//   position' = (sum_i w_i A_i) (position, 1)
//   normal'   = normalize((sum_i w_i N_i) normal)        N_i = inverse transpose of A_i's 3x3
//   tangent'  = (normalize((sum_i w_i A3_i) tangent.xyz), tangent.w)   (w, the handedness, kept)
// Exact under non-uniform and negative scale for a vertex bound to one joint (normals stay
// perpendicular to the surface); a blend of different joints is the usual LBS approximation.
//
// Dual-quaternion skinning with scale (SkinningMethod::dualQuaternion; Kavan et al. 2008, with
// VQM's M in place of their separate scale/shear pass): each palette entry's affine A is split by
// fromMatrix into [v, q, M] (a reflection stays in M, which is then negative definite); per vertex
// the rigid parts are blended as unit dual quaternions (q, (1/2)(0, v) q), each q sign-aligned to
// the q of the influence with the largest weight (the first such), the blend divided by the norm
// of its real part, and the M parts blended linearly:
//   position' = q_b (M_b position) q_b^-1 + v_b
//   normal'   = normalize(R_b M_b^-T normal)   (a singular M_b: its cofactor matrix, the same
//                                               direction where M_b is invertible)
//   tangent'  = (normalize(R_b M_b tangent.xyz), tangent.w)
// A vertex bound to one joint gets exactly that joint's transform, as with LBS; a blend of
// rotations keeps its volume where LBS collapses it (a twisted joint keeps its radius).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm {

// How a vertex blends its joints' transforms.
enum class SkinningMethod : std::uint8_t {
    linear,          // linear blend skinning: the weighted sum of the joint matrices
    dualQuaternion,  // dual-quaternion skinning with scale (the header's comment)
};

// The most joints one vertex may blend (JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1 of glTF).
inline constexpr std::uint32_t kMaxSkinInfluences = 8;

// A skinned mesh in bind (rest) space. Nothing is owned; the spans must outlive the job.
// Vertex v uses joints[v * influencesPerVertex + k] with weights[v * influencesPerVertex + k],
// k < influencesPerVertex. Weights are used divided by their sum, so they need not add up to 1;
// a vertex whose weights are negative, non-finite or all zero, or that names a joint index
// >= jointCount (zero-weight slots included), is refused by validate() with its index.
struct SkinnedMeshView {
    std::size_t vertexCount = 0;
    std::span<const glm::vec3> positions;   // vertexCount
    std::span<const glm::vec3> normals;     // empty or vertexCount
    std::span<const glm::vec4> tangents;    // empty or vertexCount; w is the handedness, kept
    std::uint32_t influencesPerVertex = 4;  // 1..kMaxSkinInfluences
    std::span<const std::uint32_t> joints;  // vertexCount * influencesPerVertex
    std::span<const float> weights;         // vertexCount * influencesPerVertex

    // The checks of SkinningJob::validate() that concern the mesh alone.
    Status validate(std::size_t jointCount) const;
};

// std430 mirror of shaders' `struct SkinJoint { vec4 affine[3]; vec4 normal[3]; }`:
// affine[r] = row r of the joint matrix's top 3x4 (rotation-scale | translation), normal[r] =
// row r of the inverse transpose of its 3x3 (w = 0). A singular joint matrix (|det| at or below
// epsilon times the product of its column lengths, e.g. a joint scaled to zero to hide a part)
// gets an all-zero normal matrix: it adds nothing to a vertex's blended normal, and a vertex
// whose blended normal is zero gets the normal (0, 0, 0) rather than NaN.
struct alignas(16) SkinPaletteStd430 {
    float affine[3][4];  // offset 0
    float normal[3][4];  // offset 48
};
static_assert(sizeof(SkinPaletteStd430) == 96);
static_assert(alignof(SkinPaletteStd430) == 16);
static_assert(offsetof(SkinPaletteStd430, affine) == 0);
static_assert(offsetof(SkinPaletteStd430, normal) == 48);

// One palette entry from a joint matrix (an affine 4x4, bottom row (0,0,0,1)), computed in T and
// stored as float. Fails on a projective or non-finite matrix, or one whose float form overflows.
template <typename T>
Result<SkinPaletteStd430> makeSkinPaletteEntry(const glm::mat<4, 4, T, glm::defaultp>& joint);

// The checks makeSkinPalette makes on its inverse bind matrices: each finite and affine (bottom
// row exactly 0 0 0 1); the message names the joint.
template <typename T>
Status validateInverseBindMatrices(std::span<const glm::mat<4, 4, T, glm::defaultp>> matrices);

// The palettes of `instances` poses of one skin: out[i * J + j] = entry(toMatrix(jointGlobals[i *
// J + j]) * inverseBindMatrices[j]) with J = inverseBindMatrices.size(). jointGlobals is
// instance-major (J * instances). On failure (size mismatch, a projective inverse bind matrix, a
// non-finite entry: the message names the joint and instance) `out` is left untouched.
template <typename T>
Status makeSkinPalette(std::span<const BasicVQM<T>> jointGlobals,
                       std::span<const glm::mat<4, 4, T, glm::defaultp>> inverseBindMatrices,
                       std::size_t instances, std::span<SkinPaletteStd430> out);

// Every transform finite: the first that is not fails with non_finite, its message naming it as
// "<element> e of instance i: <what> has a NaN or infinite entry", where the transforms are
// instance-major with `perInstance` a instance (e.g. "joint 2 of instance 1: joint global ...").
template <typename T>
Status validateFinite(std::span<const BasicVQM<T>> transforms, std::size_t perInstance,
                      const char* element, const char* what);

// Linear blend skinning of `instances` poses of one mesh, computed in T. Instance i reads
// palette[i * jointCount ..] and writes positions/normals/tangents[i * vertexCount ..]. Output
// normals (tangents) may be empty to skip them; when given they need normals (tangents) in the
// mesh and instances * vertexCount entries. Non-finite positions pass through as NaN/inf; a
// normal or tangent that skins to zero is written as zero.
//
// The palette comes one of two ways: `palette` (jointCount * instances entries), or, with
// `palette` empty, `jointGlobals` (jointCount * instances model-space joint transforms,
// instance-major) and `inverseBindMatrices` (jointCount), from which run() makes the palette as
// makeSkinPalette does (allocating it; a GPU back end makes it on the device).
//
// validate() fails, and run() writes nothing, when:
//   - the mesh fails SkinnedMeshView::validate(jointCount);
//   - positions, normals or tangents (when given) hold another count than instances *
//     vertexCount, or normals (tangents) are asked of a mesh without them (size_mismatch,
//     invalid_argument);
//   - an output overlaps the mesh, another output or the palette (invalid_argument);
//   - `method` is not a SkinningMethod (invalid_argument);
//   - with a palette: it holds another count than jointCount * instances (size_mismatch), or
//     joint globals or inverse binds are given too (invalid_argument);
//   - with joint globals: their count or the inverse binds' is wrong (size_mismatch), an inverse
//     bind is projective or non-finite (validateInverseBindMatrices), or a global is non-finite
//     (validateFinite, non_finite).
// With joint globals, run() also fails (writing nothing) where makeSkinPalette does: a palette
// entry that overflows a float.
template <typename T>
struct SkinningJob {
    SkinnedMeshView mesh;
    std::size_t jointCount = 0;
    std::size_t instances = 1;
    std::span<const SkinPaletteStd430> palette;  // jointCount * instances, or empty
    std::span<glm::vec3> positions;              // instances * vertexCount
    std::span<glm::vec3> normals;                // empty, or instances * vertexCount
    std::span<glm::vec4> tangents;               // empty, or instances * vertexCount
    // With an empty palette: jointCount * instances joint globals and jointCount inverse binds.
    std::span<const BasicVQM<T>> jointGlobals = {};
    std::span<const glm::mat<4, 4, T, glm::defaultp>> inverseBindMatrices = {};
    SkinningMethod method = SkinningMethod::linear;

    // True when the palette is to be made from jointGlobals and inverseBindMatrices.
    bool paletteFromGlobals() const noexcept {
        return palette.empty() && (!jointGlobals.empty() || !inverseBindMatrices.empty());
    }
    Status validate() const;
    Status run() const;
};

extern template struct SkinningJob<float>;
extern template struct SkinningJob<double>;

}  // namespace vqm
