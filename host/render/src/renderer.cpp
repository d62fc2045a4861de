#include "vqm/render/renderer.hpp"

#include <array>
#include <climits>
#include <cstring>

#include "renderer_impl.hpp"

namespace vqm::render {

using namespace detail;

Renderer::Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;
Renderer::~Renderer() = default;

Result<Renderer> Renderer::create(const RendererOptions& options) {
    auto impl = std::make_unique<Impl>();
    auto device = openDevice(options);
    if (!device) return device.error();
    impl->device = std::move(*device);
    auto pipeline = createPipeline(impl->device);
    if (!pipeline) return pipeline.error();
    impl->pipeline = std::move(*pipeline);
    auto commands = createCommands(impl->device);
    if (!commands) return commands.error();
    impl->commands = std::move(*commands);
    Renderer r;
    r.impl_ = std::move(impl);
    return r;
}

VkInstance Renderer::instance() const noexcept {
    return impl_->device.instance.get();
}
VkPhysicalDevice Renderer::physicalDevice() const noexcept {
    return impl_->device.physical;
}
VkDevice Renderer::device() const noexcept {
    return impl_->device.device.get();
}
std::uint32_t Renderer::queueFamily() const noexcept {
    return impl_->device.family;
}
VkQueue Renderer::queue() const noexcept {
    return impl_->device.queue;
}
PFN_vkGetInstanceProcAddr Renderer::getInstanceProcAddr() const noexcept {
    return vkGetInstanceProcAddr;
}
std::uint32_t Renderer::apiVersion() const noexcept {
    return VK_API_VERSION_1_1;
}
const std::string& Renderer::deviceName() const noexcept {
    return impl_->device.name;
}
FrameTimes Renderer::lastFrameTimes() const noexcept {
    return impl_->times;
}

Renderer::VertexBuffers Renderer::vertexBuffers() const noexcept {
    return {impl_->positions.buffer.get(), impl_->normals.buffer.get(), impl_->positions.bytes};
}

// Copies each data[k] into targets[k] through one staging buffer, then a barrier makes the
// writes visible to (dstStage, dstAccess); submits and waits.
Status Renderer::Impl::upload(std::span<const std::span<const std::byte>> data,
                              std::span<const VkBuffer> targets, VkPipelineStageFlags dstStage,
                              VkAccessFlags dstAccess) {
    VkDeviceSize total = 0;
    for (const auto& d : data) total += d.size();
    auto staging = createBuffer(device, total, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, Memory::host);
    if (!staging) return staging.error();
    if (auto s = begin(commands); !s) return s;
    VkDeviceSize offset = 0;
    for (std::size_t k = 0; k < data.size(); ++k) {
        std::memcpy(staging->mapped + offset, data[k].data(), data[k].size());
        const VkBufferCopy copy{offset, 0, data[k].size()};
        vkCmdCopyBuffer(commands.buffer, staging->buffer.get(), targets[k], 1, &copy);
        offset += data[k].size();
    }
    VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    barrier.dstAccessMask = dstAccess;
    vkCmdPipelineBarrier(commands.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, dstStage, 0, 1, &barrier,
                         0, nullptr, 0, nullptr);
    return submitAndWait(device, commands);
}

Status Renderer::setMesh(std::size_t vertexCount, std::uint32_t instances,
                         std::span<const std::uint32_t> indices) {
    if (vertexCount == 0 || instances == 0 || vertexCount * instances > std::size_t(INT32_MAX))
        return makeError(Errc::invalid_argument,
                         "a mesh needs 1 to 2^31 - 1 vertices over all instances");
    if (indices.empty() || indices.size() % 3 != 0 || indices.size() > UINT32_MAX)
        return makeError(Errc::invalid_argument, "a triangle list needs a multiple of 3 indices");
    for (std::size_t k = 0; k < indices.size(); ++k)
        if (indices[k] >= vertexCount)
            return makeError(Errc::invalid_argument,
                             "index " + std::to_string(k) + " is outside the mesh's vertices");
    Impl& m = *impl_;
    m.vertexCount = 0;
    m.positions = {};
    m.normals = {};
    m.indices = {};
    const VkDeviceSize bytes = 12 * VkDeviceSize(vertexCount) * instances;
    const VkBufferUsageFlags vertexUsage = VK_BUFFER_USAGE_VERTEX_BUFFER_BIT |
                                           VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                           VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    for (OwnedBuffer* b : {&m.positions, &m.normals}) {
        auto buffer = createBuffer(m.device, bytes, vertexUsage, Memory::device);
        if (!buffer) return buffer.error();
        *b = std::move(*buffer);
    }
    auto index = createBuffer(m.device, indices.size_bytes(),
                              VK_BUFFER_USAGE_INDEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                              Memory::device);
    if (!index) return index.error();
    m.indices = std::move(*index);
    const std::array<std::span<const std::byte>, 1> data{std::as_bytes(indices)};
    const std::array<VkBuffer, 1> targets{m.indices.buffer.get()};
    if (auto s =
            m.upload(data, targets, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, VK_ACCESS_INDEX_READ_BIT);
        !s)
        return s;
    m.vertexCount = vertexCount;
    m.instances = instances;
    m.indexCount = std::uint32_t(indices.size());
    return {};
}

Status Renderer::uploadVertices(std::span<const glm::vec3> positions,
                                std::span<const glm::vec3> normals) {
    Impl& m = *impl_;
    if (m.vertexCount == 0) return makeError(Errc::invalid_argument, "no mesh: call setMesh first");
    const std::size_t n = m.vertexCount * m.instances;
    if (positions.size() != n || normals.size() != n)
        return makeError(Errc::size_mismatch, "positions and normals need " + std::to_string(n) +
                                                  " vertices each (instances x vertexCount)");
    const std::array<std::span<const std::byte>, 2> data{std::as_bytes(positions),
                                                         std::as_bytes(normals)};
    const std::array<VkBuffer, 2> targets{m.positions.buffer.get(), m.normals.buffer.get()};
    return m.upload(data, targets, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT,
                    VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT);
}

}  // namespace vqm::render
