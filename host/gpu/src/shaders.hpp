// The SPIR-V of vqm's compute shaders, compiled from shaders/*.comp at build time and embedded in
// the library (shaders/CMakeLists.txt). shaders.cpp is the only file that includes the generated
// headers.
#pragma once

#include <cstdint>
#include <span>

namespace vqm::gpu::shaders {

// shaders/transform_points.comp: formula (1) over points, normals by the inverse transpose.
std::span<const std::uint32_t> transformPoints() noexcept;
// shaders/local_to_model.comp: hierarchy concatenation, by levels or by pointer jumping.
std::span<const std::uint32_t> localToModel() noexcept;
// shaders/skin_palette.comp: skinning palettes, one per joint per instance.
std::span<const std::uint32_t> skinPalette() noexcept;
// shaders/skin.comp: linear blend skinning of positions, normals and tangents.
std::span<const std::uint32_t> skin() noexcept;

}  // namespace vqm::gpu::shaders
