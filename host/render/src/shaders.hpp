// SPIR-V of host/render/shaders, embedded at build time.
#pragma once

#include <cstdint>
#include <span>

namespace vqm::render::detail {

std::span<const std::uint32_t> meshVertexShader();
std::span<const std::uint32_t> meshFragmentShader();

}  // namespace vqm::render::detail
