// A crowd for the renderer: K instances of a glTF model's skinned primitives, posed at their own
// times and placed on a square grid in the x-z plane, skinned on the CPU with vqm's reference
// (vqm::SkinningJob<double> over vqm::gltf's posing). The device path (vqm's pose + skin into
// the renderer's vertex buffers) replaces skinCrowdOnCpu, not the layout.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::render {

// The animation `nameOrIndex` names: an exact animation name, else a decimal index; empty gives
// animation 0, or -1 (the rest pose) for a model without animations. Errc::invalid_argument
// (the message names --animation) when nothing matches.
Result<std::int32_t> findAnimation(const gltf::Model& model, std::string_view nameOrIndex);

// Where instance i of `instances` stands: with n = ceil(sqrt(instances)) columns, column i % n
// and row i / n, at ((column - (n - 1) / 2) * spacing, 0, (row - (n - 1) / 2) * spacing): the
// grid is centred on the origin.
Vec3<double> gridOffset(std::size_t i, std::size_t instances, double spacing);

struct CrowdOptions {
    std::int32_t animation = -1;  // -1: the rest pose
    double time = 0.0;            // instance i at time + i * timeStep
    double timeStep = 0.0;
    gltf::TimeMode mode = gltf::TimeMode::clamp;
    std::uint32_t instances = 1;  // >= 1
};

// One instance's mesh is every skinned primitive with triangles (a list, strip or fan),
// concatenated in model order: vertexCount vertices, indices into [0, vertexCount). Instance
// i's vertex v is positions[i * vertexCount + v] (scene space, offset by gridOffset), its normal
// normals[...] (unit, or zero where the primitive has none): the layout vqm's skinning writes.
struct Crowd {
    std::size_t vertexCount = 0;
    std::uint32_t instances = 0;
    double spacing = 0.0;  // 1.25 x the larger x or z extent of instance 0 (1 when that is 0)
    std::vector<std::uint32_t> indices;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
};

// Poses and skins the crowd. Errors: Errc::invalid_argument (instances 0, no skinned primitive
// with triangles), those of gltf::poseNodes, vqm::makeSkinPalette and vqm::SkinningJob.
Result<Crowd> skinCrowdOnCpu(const gltf::Model& model, const CrowdOptions& options);

}  // namespace vqm::render
