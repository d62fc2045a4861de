// The only file that includes the generated SPIR-V headers (they lack <cstdint>).
#include <cstdint>

#include "shaders.hpp"

#include "vqm/render/shaders/mesh_frag.h"
#include "vqm/render/shaders/mesh_vert.h"

namespace vqm::render::detail {

std::span<const std::uint32_t> meshVertexShader() {
    return k_mesh_vert;
}
std::span<const std::uint32_t> meshFragmentShader() {
    return k_mesh_frag;
}

}  // namespace vqm::render::detail
