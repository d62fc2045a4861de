// glTF 2.0 models (.gltf with external or data-URI buffers, .glb) read into a plain data model
// for posing and skinning: the node tree, skins, animations (translation, rotation and scale
// channels) and the skinned mesh primitives as flat arrays (the layout of vqm::SkinnedMeshView).
//
// The reader is tinygltf (Debian libtinygltf-dev) for the JSON, the GLB container and the URIs;
// everything it hands over is then checked here, because the checks that matter for posing and
// skinning are not tinygltf's: every accessor and buffer view range against its buffer (sparse
// indices and values too), joint indices against the skin's joint count, weights non-negative
// and not all zero, node, mesh, skin and accessor indices in range, the node tree a forest,
// animation samplers of a supported interpolation with consistent key counts. Any violation is
// one Result error (one line, no newline) naming the object at fault; nothing is half loaded.
//
// Units and conventions: glTF's (metres, right-handed, y up, radians); quaternions are built with
// vqm::quatWXYZ from glTF's [x, y, z, w]; matrices are vqm/GLM column-major.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "vqm/result.hpp"
#include "vqm/skinning.hpp"
#include "vqm/vqm.hpp"

namespace vqm::gltf {

struct Node {
    std::string name;
    std::int32_t parent = -1;  // -1 for a root
    std::vector<std::int32_t> children;
    // The rest (bind-time) local transform: from the node's TRS, or from its matrix by polar
    // decomposition (vqm::fromMatrix: a reflection stays in M).
    VQMd local;
    bool fromMatrix = false;   // the node gave a matrix rather than TRS
    Mat4<double> matrix{1.0};  // that matrix as given (identity for a TRS node)
    // The TRS as the file gives it (identity parts where absent; decomposed from the matrix
    // for fromMatrix nodes, by translation = column 3, rotation = q, scale = diag of M, which
    // is exact only when M is diagonal). Animation channels replace these parts.
    Vec3<double> translation{0.0};
    Quat<double> rotation = quatWXYZ(1.0, 0.0, 0.0, 0.0);
    Vec3<double> scale{1.0};
    std::int32_t mesh = -1;
    std::int32_t skin = -1;
};

struct Skin {
    std::string name;
    std::vector<std::int32_t> joints;  // node indices
    // One per joint; identity matrices when the file gives none (glTF 2.0, Skins).
    std::vector<Mat4<double>> inverseBindMatrices;
    std::vector<Mat4<float>> inverseBindMatricesFloat;  // the same, rounded to float
    std::int32_t skeleton = -1;  // the node the file names as the skeleton root, or -1
};

enum class Path { translation, rotation, scale };
enum class Interpolation { linear, step, cubicSpline };

const char* pathName(Path p) noexcept;
const char* interpolationName(Interpolation i) noexcept;

// One animation sampler, its keys as read (normalized integer outputs converted to float as
// the specification says).
struct Sampler {
    Interpolation interpolation = Interpolation::linear;
    std::uint32_t components = 3;  // 3 for translation and scale, 4 (x, y, z, w) for rotation
    std::vector<float> times;      // strictly increasing, seconds
    // LINEAR, STEP: times.size() * components values. CUBICSPLINE: times.size() * 3 *
    // components, per key in-tangent, value, out-tangent (glTF 2.0, Appendix C).
    std::vector<float> values;
};

struct Channel {
    std::int32_t node = 0;
    Path path = Path::translation;
    std::int32_t sampler = 0;
};

struct Animation {
    std::string name;
    std::vector<Sampler> samplers;
    std::vector<Channel> channels;  // only translation, rotation and scale channels
    double start = 0.0;             // the clip's range: the first and last key of any sampler
    double end = 0.0;
};

// One primitive of a mesh that a skinned node instantiates, decoded to flat arrays.
struct SkinnedPrimitive {
    std::int32_t node = 0;  // the node that instantiates the mesh with `skin`
    std::int32_t mesh = 0;
    std::int32_t primitive = 0;
    std::int32_t skin = 0;
    std::string meshName;
    std::size_t vertexCount = 0;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;   // one per vertex, or empty
    std::vector<glm::vec4> tangents;  // one per vertex (w = handedness), or empty
    // influencesPerVertex (4, or 8 with JOINTS_1/WEIGHTS_1) slots a vertex; joint indices index
    // the skin's joints (checked < joint count); weights as floats (normalized integers
    // converted), non-negative, not all zero, not renormalised.
    std::uint32_t influencesPerVertex = 4;
    std::vector<std::uint32_t> joints;
    std::vector<float> weights;
    // Triangle list indices: TRIANGLES as given (an unindexed primitive gets 0..n-1), strips
    // and fans triangulated into a list with the first triangle's winding; empty for points and
    // lines (skinned, but with no faces to write).
    std::vector<std::uint32_t> indices;
    std::int32_t mode = 4;

    // The arrays as vqm::SkinningJob takes them (valid while this primitive lives unchanged).
    SkinnedMeshView view() const {
        return {vertexCount, positions, normals, tangents, influencesPerVertex, joints, weights};
    }
};

struct Model {
    std::vector<Node> nodes;
    std::vector<Skin> skins;
    std::vector<Animation> animations;
    std::vector<SkinnedPrimitive> primitives;
    // Things read but not supported, one line each (morph-target weights channels, morph
    // targets on skinned primitives, ...).
    std::vector<std::string> warnings;

    // The parent array of the node tree (-1 for roots), as vqm::LocalToModelJob takes it.
    std::vector<std::int32_t> parents() const;
    // The rest local transforms of every node.
    std::vector<VQMd> restLocals() const;
};

// Loads a .gltf or .glb file (chosen by content: a GLB starts with "glTF"). External buffers are
// resolved beside the file. Errors: Errc::io (unreadable file or buffer), Errc::parse (bad JSON
// or GLB, a missing buffer), Errc::index_out_of_range (an index or range outside its array or
// buffer), Errc::hierarchy_cycle, Errc::unsupported (an unsupported interpolation, component
// type or required extension), Errc::invalid_argument (bad weights, bad keys). The message
// starts with the file name.
Result<Model> load(const std::filesystem::path& file);

// The same from bytes in memory (`name` for messages, `baseDir` for external URIs).
Result<Model> loadFromMemory(std::span<const unsigned char> bytes, const std::string& name,
                             const std::filesystem::path& baseDir);

}  // namespace vqm::gltf
