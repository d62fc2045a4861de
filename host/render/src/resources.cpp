#include "resources.hpp"

namespace vqm::render::detail {

namespace {

Result<gpu::UniqueDeviceMemory> allocate(const Device& d, const VkMemoryRequirements& req,
                                         VkMemoryPropertyFlags flags) {
    const std::uint32_t type = findMemoryType(d.memory, req.memoryTypeBits, flags);
    if (type == UINT32_MAX)
        return makeError(Errc::unsupported, "the device has no memory type for this resource");
    VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    info.allocationSize = req.size;
    info.memoryTypeIndex = type;
    return createOwned<gpu::UniqueDeviceMemory>(d.device.get(), vkAllocateMemory, info,
                                                "vkAllocateMemory");
}

}  // namespace

Result<OwnedBuffer> createBuffer(const Device& d, VkDeviceSize bytes, VkBufferUsageFlags usage,
                                 Memory memory) {
    VkDevice dev = d.device.get();
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = bytes;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    auto buffer = createOwned<gpu::UniqueBuffer>(dev, vkCreateBuffer, info, "vkCreateBuffer");
    if (!buffer) return buffer.error();
    VkMemoryRequirements req{};
    vkGetBufferMemoryRequirements(dev, buffer->get(), &req);
    const VkMemoryPropertyFlags flags =
        memory == Memory::host
            ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
            : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
    auto mem = allocate(d, req, flags);
    if (!mem) return mem.error();
    OwnedBuffer b{std::move(*mem), std::move(*buffer), bytes, nullptr};
    if (auto s = gpu::check(vkBindBufferMemory(dev, b.buffer.get(), b.memory.get(), 0),
                            "vkBindBufferMemory");
        !s)
        return s.error();
    if (memory == Memory::host) {
        void* p = nullptr;
        if (auto s = gpu::check(vkMapMemory(dev, b.memory.get(), 0, VK_WHOLE_SIZE, 0, &p),
                                "vkMapMemory");
            !s)
            return s.error();
        b.mapped = static_cast<std::byte*>(p);
    }
    return b;
}

Result<OwnedImage> createImage(const Device& d, std::uint32_t width, std::uint32_t height,
                               VkFormat format, VkImageUsageFlags usage,
                               VkImageAspectFlags aspect) {
    VkDevice dev = d.device.get();
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = format;
    info.extent = {width, height, 1};
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = usage;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    auto image = createOwned<UniqueImage>(dev, vkCreateImage, info, "vkCreateImage");
    if (!image) return image.error();
    VkMemoryRequirements req{};
    vkGetImageMemoryRequirements(dev, image->get(), &req);
    auto mem = allocate(d, req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (!mem) return mem.error();
    OwnedImage out{std::move(*mem), std::move(*image), {}};
    if (auto s = gpu::check(vkBindImageMemory(dev, out.image.get(), out.memory.get(), 0),
                            "vkBindImageMemory");
        !s)
        return s.error();
    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = out.image.get();
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = format;
    view.subresourceRange = {aspect, 0, 1, 0, 1};
    auto v = createOwned<UniqueImageView>(dev, vkCreateImageView, view, "vkCreateImageView");
    if (!v) return v.error();
    out.view = std::move(*v);
    return out;
}

Result<Commands> createCommands(const Device& d) {
    VkDevice dev = d.device.get();
    VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = d.family;
    auto p =
        createOwned<gpu::UniqueCommandPool>(dev, vkCreateCommandPool, pool, "vkCreateCommandPool");
    if (!p) return p.error();
    Commands c;
    c.pool = std::move(*p);
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = c.pool.get();
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    if (auto s = gpu::check(vkAllocateCommandBuffers(dev, &alloc, &c.buffer),
                            "vkAllocateCommandBuffers");
        !s)
        return s.error();
    const VkFenceCreateInfo fence{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    auto f = createOwned<gpu::UniqueFence>(dev, vkCreateFence, fence, "vkCreateFence");
    if (!f) return f.error();
    c.fence = std::move(*f);
    if (d.timestampBits == 0) return c;
    VkQueryPoolCreateInfo query{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    query.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query.queryCount = 2;
    auto q = createOwned<gpu::UniqueQueryPool>(dev, vkCreateQueryPool, query, "vkCreateQueryPool");
    if (!q) return q.error();
    c.timestamps = std::move(*q);
    return c;
}

Status begin(const Commands& c) {
    if (auto s = gpu::check(vkResetCommandBuffer(c.buffer, 0), "vkResetCommandBuffer"); !s)
        return s;
    VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    return gpu::check(vkBeginCommandBuffer(c.buffer, &info), "vkBeginCommandBuffer");
}

Status submitAndWait(const Device& d, const Commands& c) {
    if (auto s = gpu::check(vkEndCommandBuffer(c.buffer), "vkEndCommandBuffer"); !s) return s;
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &c.buffer;
    if (auto s = gpu::check(vkQueueSubmit(d.queue, 1, &submit, c.fence.get()), "vkQueueSubmit"); !s)
        return s;
    VkFence f = c.fence.get();
    const VkResult r = vkWaitForFences(d.device.get(), 1, &f, VK_TRUE, UINT64_MAX);
    if (auto s = gpu::check(r, "vkWaitForFences"); !s) return s;
    if (r != VK_SUCCESS) return makeError(Errc::device, "vkWaitForFences did not complete");
    return gpu::check(vkResetFences(d.device.get(), 1, &f), "vkResetFences");
}

}  // namespace vqm::render::detail
