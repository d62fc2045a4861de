// Renderer::renderFrame: the offscreen targets, and what one frame records (the frame contract
// of renderer.hpp).
#include <array>
#include <chrono>
#include <cstring>

#include "vqm/render/renderer.hpp"

#include "renderer_impl.hpp"

namespace vqm::render {

using namespace detail;

static_assert(sizeof(glm::vec3) == 12, "vertex buffers hold packed float x, y, z");

// (Re)creates the colour and depth images, the framebuffer and the read-back buffer for `wanted`.
Status Renderer::Impl::ensureTargets(ImageSize wanted) {
    if (wanted.width == size.width && wanted.height == size.height) return {};
    size = {0, 0};
    framebuffer.reset();
    auto c = createImage(device, wanted.width, wanted.height, kColourFormat,
                         VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                         VK_IMAGE_ASPECT_COLOR_BIT);
    if (!c) return c.error();
    colour = std::move(*c);
    auto d = createImage(device, wanted.width, wanted.height, kDepthFormat,
                         VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, VK_IMAGE_ASPECT_DEPTH_BIT);
    if (!d) return d.error();
    depth = std::move(*d);
    const std::array<VkImageView, 2> views{colour.view.get(), depth.view.get()};
    VkFramebufferCreateInfo info{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
    info.renderPass = pipeline.renderPass.get();
    info.attachmentCount = std::uint32_t(views.size());
    info.pAttachments = views.data();
    info.width = wanted.width;
    info.height = wanted.height;
    info.layers = 1;
    auto fb = createOwned<UniqueFramebuffer>(device.device.get(), vkCreateFramebuffer, info,
                                             "vkCreateFramebuffer");
    if (!fb) return fb.error();
    framebuffer = std::move(*fb);
    auto rb = createBuffer(device, 4 * VkDeviceSize(wanted.width) * wanted.height,
                           VK_BUFFER_USAGE_TRANSFER_DST_BIT, Memory::host);
    if (!rb) return rb.error();
    readback = std::move(*rb);
    size = wanted;
    return {};
}

// Compute shader writes (the skinning the hook recorded) -> vertex attribute reads.
void Renderer::Impl::recordVertexBarrier() const {
    std::array<VkBufferMemoryBarrier, 2> b{};
    const std::array<VkBuffer, 2> buffers{positions.buffer.get(), normals.buffer.get()};
    for (std::size_t k = 0; k < b.size(); ++k) {
        b[k] = {VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER};
        b[k].srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        b[k].dstAccessMask = VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT;
        b[k].srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b[k].dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b[k].buffer = buffers[k];
        b[k].size = VK_WHOLE_SIZE;
    }
    vkCmdPipelineBarrier(commands.buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                         VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, 0, 0, nullptr, std::uint32_t(b.size()),
                         b.data(), 0, nullptr);
}

namespace {

// The light comes from above, left of and behind the camera: a fixed direction in view space.
FramePushConstants pushConstants(const Camera& camera) {
    FramePushConstants p;
    p.viewProjection = glm::mat4(camera.viewProjection());
    const Mat4<double>& v = camera.view;  // rows of its rotation: right, up, back
    const Vec3<double> right(v[0][0], v[1][0], v[2][0]);
    const Vec3<double> up(v[0][1], v[1][1], v[2][1]);
    const Vec3<double> back(v[0][2], v[1][2], v[2][2]);
    p.light = glm::vec4(glm::vec3(glm::normalize(back + 0.7 * up - 0.4 * right)), 0.0f);
    p.colour = glm::vec4(0.85f, 0.78f, 0.68f, 1.0f);
    return p;
}

}  // namespace

void Renderer::Impl::recordPass(const Camera& camera) const {
    VkCommandBuffer cb = commands.buffer;
    std::array<VkClearValue, 2> clear{};
    clear[0].color = {{0.0f, 0.0f, 0.0f, 0.0f}};
    clear[1].depthStencil = {1.0f, 0};
    VkRenderPassBeginInfo info{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    info.renderPass = pipeline.renderPass.get();
    info.framebuffer = framebuffer.get();
    info.renderArea = {{0, 0}, {size.width, size.height}};
    info.clearValueCount = std::uint32_t(clear.size());
    info.pClearValues = clear.data();
    vkCmdBeginRenderPass(cb, &info, VK_SUBPASS_CONTENTS_INLINE);
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline.pipeline.get());
    const VkViewport viewport{0.0f, 0.0f, float(size.width), float(size.height), 0.0f, 1.0f};
    const VkRect2D scissor{{0, 0}, {size.width, size.height}};
    vkCmdSetViewport(cb, 0, 1, &viewport);
    vkCmdSetScissor(cb, 0, 1, &scissor);
    const FramePushConstants push = pushConstants(camera);
    vkCmdPushConstants(cb, pipeline.layout.get(),
                       VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof push,
                       &push);
    const std::array<VkBuffer, 2> vertex{positions.buffer.get(), normals.buffer.get()};
    const std::array<VkDeviceSize, 2> offsets{0, 0};
    vkCmdBindVertexBuffers(cb, 0, 2, vertex.data(), offsets.data());
    vkCmdBindIndexBuffer(cb, indices.buffer.get(), 0, VK_INDEX_TYPE_UINT32);
    for (std::uint32_t i = 0; i < instances; ++i)
        vkCmdDrawIndexed(cb, indexCount, 1, 0, std::int32_t(i * vertexCount), 0);
    vkCmdEndRenderPass(cb);
}

// The render pass left the image in TRANSFER_SRC after its colour writes (its dependency).
void Renderer::Impl::recordReadback() const {
    VkBufferImageCopy copy{};
    copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    copy.imageExtent = {size.width, size.height, 1};
    vkCmdCopyImageToBuffer(commands.buffer, colour.image.get(),
                           VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.buffer.get(), 1, &copy);
    VkMemoryBarrier toHost{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    toHost.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    toHost.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(commands.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &toHost, 0, nullptr, 0, nullptr);
}

Status Renderer::Impl::record(const Camera& camera, const RecordHook& beforeDraw) {
    if (auto s = begin(commands); !s) return s;
    if (commands.timestamps) {
        vkCmdResetQueryPool(commands.buffer, commands.timestamps.get(), 0, 2);
        vkCmdWriteTimestamp(commands.buffer, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
                            commands.timestamps.get(), 0);
    }
    if (beforeDraw) {
        if (auto s = beforeDraw(commands.buffer); !s) {
            (void)vkEndCommandBuffer(commands.buffer);  // nothing is submitted
            return s;
        }
    }
    recordVertexBarrier();
    recordPass(camera);
    recordReadback();
    if (commands.timestamps)
        vkCmdWriteTimestamp(commands.buffer, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT,
                            commands.timestamps.get(), 1);
    return {};
}

// The device time between the frame's two timestamps; -1 ns without timestamps.
Result<std::chrono::nanoseconds> Renderer::Impl::deviceTime() const {
    if (!commands.timestamps) return std::chrono::nanoseconds(-1);
    std::array<std::uint64_t, 2> ticks{};
    if (auto s =
            gpu::check(vkGetQueryPoolResults(device.device.get(), commands.timestamps.get(), 0, 2,
                                             sizeof ticks, ticks.data(), sizeof(std::uint64_t),
                                             VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                       "vkGetQueryPoolResults");
        !s)
        return s.error();
    const std::uint64_t mask = device.timestampBits >= 64
                                   ? ~std::uint64_t(0)
                                   : (std::uint64_t(1) << device.timestampBits) - 1;
    const double ns = double((ticks[1] - ticks[0]) & mask) * device.timestampPeriodNs;
    return std::chrono::nanoseconds(std::int64_t(ns));
}

Result<Image> Renderer::renderFrame(const Camera& camera, const RecordHook& beforeDraw) {
    Impl& m = *impl_;
    if (m.vertexCount == 0) return makeError(Errc::invalid_argument, "no mesh: call setMesh first");
    CameraOptions limits;
    limits.size = camera.size;
    if (auto s = limits.validate(); !s) return s.error();
    if (auto s = m.ensureTargets(camera.size); !s) return s.error();
    const auto start = std::chrono::steady_clock::now();
    if (auto s = m.record(camera, beforeDraw); !s) return s.error();
    const auto recorded = std::chrono::steady_clock::now();
    if (auto s = submitAndWait(m.device, m.commands); !s) return s.error();
    Image image;
    image.width = m.size.width;
    image.height = m.size.height;
    image.rgba.resize(4 * std::size_t(image.width) * image.height);
    std::memcpy(image.rgba.data(), m.readback.mapped, image.rgba.size());
    const auto end = std::chrono::steady_clock::now();
    auto deviceTime = m.deviceTime();
    if (!deviceTime) return deviceTime.error();
    m.times.record = recorded - start;
    m.times.total = end - start;
    m.times.device = *deviceTime;
    return image;
}

}  // namespace vqm::render
