#include "pipeline.hpp"

#include <array>

#include "shaders.hpp"

namespace vqm::render::detail {

namespace {

bool attachmentFormat(const Device& d, VkFormat format, VkFormatFeatureFlags feature) {
    VkFormatProperties p{};
    vkGetPhysicalDeviceFormatProperties(d.physical, format, &p);
    return (p.optimalTilingFeatures & feature) == feature;
}

// Colour: cleared, stored, left in TRANSFER_SRC for the copy. Depth: cleared, not stored. The
// external dependencies order the previous frame's copy and depth writes before this frame's
// clears, and this frame's colour writes before its copy.
Result<UniqueRenderPass> createRenderPass(const Device& d) {
    std::array<VkAttachmentDescription, 2> att{};
    att[0] = {0,
              kColourFormat,
              VK_SAMPLE_COUNT_1_BIT,
              VK_ATTACHMENT_LOAD_OP_CLEAR,
              VK_ATTACHMENT_STORE_OP_STORE,
              VK_ATTACHMENT_LOAD_OP_DONT_CARE,
              VK_ATTACHMENT_STORE_OP_DONT_CARE,
              VK_IMAGE_LAYOUT_UNDEFINED,
              VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL};
    att[1] = {0,
              kDepthFormat,
              VK_SAMPLE_COUNT_1_BIT,
              VK_ATTACHMENT_LOAD_OP_CLEAR,
              VK_ATTACHMENT_STORE_OP_DONT_CARE,
              VK_ATTACHMENT_LOAD_OP_DONT_CARE,
              VK_ATTACHMENT_STORE_OP_DONT_CARE,
              VK_IMAGE_LAYOUT_UNDEFINED,
              VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    const VkAttachmentReference colour{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    const VkAttachmentReference depth{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &colour;
    subpass.pDepthStencilAttachment = &depth;
    const VkPipelineStageFlags fragmentTests =
        VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    const VkAccessFlags depthAccess =
        VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
    std::array<VkSubpassDependency, 2> deps{};
    deps[0] = {VK_SUBPASS_EXTERNAL,
               0,
               VK_PIPELINE_STAGE_TRANSFER_BIT | fragmentTests,
               VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | fragmentTests,
               VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
               VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | depthAccess,
               0};
    deps[1] = {0,
               VK_SUBPASS_EXTERNAL,
               VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
               VK_PIPELINE_STAGE_TRANSFER_BIT,
               VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
               VK_ACCESS_TRANSFER_READ_BIT,
               0};
    VkRenderPassCreateInfo info{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    info.attachmentCount = std::uint32_t(att.size());
    info.pAttachments = att.data();
    info.subpassCount = 1;
    info.pSubpasses = &subpass;
    info.dependencyCount = std::uint32_t(deps.size());
    info.pDependencies = deps.data();
    return createOwned<UniqueRenderPass>(d.device.get(), vkCreateRenderPass, info,
                                         "vkCreateRenderPass");
}

Result<gpu::UniqueShaderModule> shaderModule(const Device& d, std::span<const std::uint32_t> code) {
    VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    info.codeSize = code.size_bytes();
    info.pCode = code.data();
    return createOwned<gpu::UniqueShaderModule>(d.device.get(), vkCreateShaderModule, info,
                                                "vkCreateShaderModule");
}

Result<gpu::UniquePipelineLayout> createLayout(const Device& d) {
    const VkPushConstantRange range{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                                    sizeof(FramePushConstants)};
    VkPipelineLayoutCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    info.pushConstantRangeCount = 1;
    info.pPushConstantRanges = &range;
    return createOwned<gpu::UniquePipelineLayout>(d.device.get(), vkCreatePipelineLayout, info,
                                                  "vkCreatePipelineLayout");
}

// The fixed-function state: two vec3 vertex bindings, triangle lists, no culling, depth LESS,
// viewport and scissor dynamic (so that a new image size needs no new pipeline).
struct FixedState {
    std::array<VkVertexInputBindingDescription, 2> bindings{
        {{0, 12, VK_VERTEX_INPUT_RATE_VERTEX}, {1, 12, VK_VERTEX_INPUT_RATE_VERTEX}}};
    std::array<VkVertexInputAttributeDescription, 2> attributes{
        {{0, 0, VK_FORMAT_R32G32B32_SFLOAT, 0}, {1, 1, VK_FORMAT_R32G32B32_SFLOAT, 0}}};
    VkPipelineVertexInputStateCreateInfo input{
        VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
    VkPipelineInputAssemblyStateCreateInfo assembly{
        VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
    VkPipelineViewportStateCreateInfo viewport{
        VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
    VkPipelineRasterizationStateCreateInfo raster{
        VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
    VkPipelineMultisampleStateCreateInfo multisample{
        VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
    VkPipelineDepthStencilStateCreateInfo depth{
        VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
    VkPipelineColorBlendAttachmentState blendAttachment{};
    VkPipelineColorBlendStateCreateInfo blend{
        VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
    std::array<VkDynamicState, 2> dynamicStates{VK_DYNAMIC_STATE_VIEWPORT,
                                                VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dynamic{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};

    FixedState() {
        input.vertexBindingDescriptionCount = std::uint32_t(bindings.size());
        input.pVertexBindingDescriptions = bindings.data();
        input.vertexAttributeDescriptionCount = std::uint32_t(attributes.size());
        input.pVertexAttributeDescriptions = attributes.data();
        assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
        viewport.viewportCount = 1;
        viewport.scissorCount = 1;
        raster.polygonMode = VK_POLYGON_MODE_FILL;
        raster.cullMode = VK_CULL_MODE_NONE;
        raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
        raster.lineWidth = 1.0f;
        multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
        depth.depthTestEnable = VK_TRUE;
        depth.depthWriteEnable = VK_TRUE;
        depth.depthCompareOp = VK_COMPARE_OP_LESS;
        blendAttachment.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT |
                                         VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
        blend.attachmentCount = 1;
        blend.pAttachments = &blendAttachment;
        dynamic.dynamicStateCount = std::uint32_t(dynamicStates.size());
        dynamic.pDynamicStates = dynamicStates.data();
    }
    FixedState(const FixedState&) = delete;  // the create infos point into this object
    FixedState& operator=(const FixedState&) = delete;
};

}  // namespace

Result<Pipeline> createPipeline(const Device& d) {
    if (!attachmentFormat(d, kColourFormat, VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT) ||
        !attachmentFormat(d, kDepthFormat, VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT))
        return makeError(Errc::unsupported,
                         "the device cannot render to RGBA8 with a D32 depth buffer");
    Pipeline p;
    auto pass = createRenderPass(d);
    if (!pass) return pass.error();
    p.renderPass = std::move(*pass);
    auto layout = createLayout(d);
    if (!layout) return layout.error();
    p.layout = std::move(*layout);
    auto vert = shaderModule(d, meshVertexShader());
    if (!vert) return vert.error();
    auto frag = shaderModule(d, meshFragmentShader());
    if (!frag) return frag.error();
    std::array<VkPipelineShaderStageCreateInfo, 2> stages{};
    stages[0] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                 nullptr,
                 0,
                 VK_SHADER_STAGE_VERTEX_BIT,
                 vert->get(),
                 "main",
                 nullptr};
    stages[1] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
                 nullptr,
                 0,
                 VK_SHADER_STAGE_FRAGMENT_BIT,
                 frag->get(),
                 "main",
                 nullptr};
    const FixedState f;
    VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
    info.stageCount = std::uint32_t(stages.size());
    info.pStages = stages.data();
    info.pVertexInputState = &f.input;
    info.pInputAssemblyState = &f.assembly;
    info.pViewportState = &f.viewport;
    info.pRasterizationState = &f.raster;
    info.pMultisampleState = &f.multisample;
    info.pDepthStencilState = &f.depth;
    info.pColorBlendState = &f.blend;
    info.pDynamicState = &f.dynamic;
    info.layout = p.layout.get();
    info.renderPass = p.renderPass.get();
    VkPipeline pipeline = VK_NULL_HANDLE;
    if (auto s = gpu::check(
            vkCreateGraphicsPipelines(d.device.get(), VK_NULL_HANDLE, 1, &info, nullptr, &pipeline),
            "vkCreateGraphicsPipelines");
        !s)
        return s.error();
    p.pipeline = gpu::UniquePipeline(d.device.get(), pipeline);
    return p;
}

}  // namespace vqm::render::detail
