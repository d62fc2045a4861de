// The generated headers declare `const uint32_t k_<name>[]` without including <cstdint>, so it
// comes first; nothing else includes them (one definition of each array in the library).
#include <cstdint>

#include "shaders.hpp"

#include "vqm/shaders/local_to_model.h"
#include "vqm/shaders/skin.h"
#include "vqm/shaders/skin_palette.h"
#include "vqm/shaders/transform_points.h"

namespace vqm::gpu::shaders {

std::span<const std::uint32_t> transformPoints() noexcept {
    return k_transform_points;
}

std::span<const std::uint32_t> localToModel() noexcept {
    return k_local_to_model;
}

std::span<const std::uint32_t> skinPalette() noexcept {
    return k_skin_palette;
}

std::span<const std::uint32_t> skin() noexcept {
    return k_skin;
}

}  // namespace vqm::gpu::shaders
