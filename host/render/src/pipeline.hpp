// The renderer's render pass and graphics pipeline, and the push constants its shaders read.
#pragma once

#include "resources.hpp"
#include "vqm/vqm.hpp"

namespace vqm::render::detail {

inline constexpr VkFormat kColourFormat = VK_FORMAT_R8G8B8A8_UNORM;
inline constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;

// host/render/shaders/mesh.vert and mesh.frag's `Frame` push-constant block (std430 offsets).
struct FramePushConstants {
    glm::mat4 viewProjection{1.0f};  // offset 0
    glm::vec4 light{0.0f};           // offset 64: unit direction towards the light, w unused
    glm::vec4 colour{1.0f};          // offset 80: base colour, w unused
};
static_assert(sizeof(FramePushConstants) == 96);

struct Pipeline {
    UniqueRenderPass renderPass;
    gpu::UniquePipelineLayout layout;
    gpu::UniquePipeline pipeline;
};

// Errors: Errc::unsupported (RGBA8 or D32 not usable as attachments), Errc::device.
Result<Pipeline> createPipeline(const Device& d);

}  // namespace vqm::render::detail
