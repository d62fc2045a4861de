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
    VkDeviceMemory memory = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkAllocateMemory(d.device.get(), &info, nullptr, &memory),
                            "vkAllocateMemory");
        !s)
        return s.error();
    return gpu::UniqueDeviceMemory(d.device.get(), memory);
}

}  // namespace

Result<OwnedBuffer> createBuffer(const Device& d, VkDeviceSize bytes, VkBufferUsageFlags usage,
                                 Memory memory) {
    VkDevice dev = d.device.get();
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = bytes;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VkBuffer buffer = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkCreateBuffer(dev, &info, nullptr, &buffer), "vkCreateBuffer"); !s)
        return s.error();
    OwnedBuffer b;
    b.buffer = gpu::UniqueBuffer(dev, buffer);
    b.bytes = bytes;
    VkMemoryRequirements req{};
    vkGetBufferMemoryRequirements(dev, buffer, &req);
    const VkMemoryPropertyFlags flags =
        memory == Memory::host
            ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
            : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
    auto mem = allocate(d, req, flags);
    if (!mem) return mem.error();
    b.memory = std::move(*mem);
    if (auto s = gpu::check(vkBindBufferMemory(dev, buffer, b.memory.get(), 0), "vkBindBufferMemory");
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
                               VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect) {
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
    VkImage image = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkCreateImage(dev, &info, nullptr, &image), "vkCreateImage"); !s)
        return s.error();
    OwnedImage out;
    out.image = UniqueImage(dev, image);
    VkMemoryRequirements req{};
    vkGetImageMemoryRequirements(dev, image, &req);
    auto mem = allocate(d, req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (!mem) return mem.error();
    out.memory = std::move(*mem);
    if (auto s = gpu::check(vkBindImageMemory(dev, image, out.memory.get(), 0), "vkBindImageMemory"); !s)
        return s.error();
    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = image;
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = format;
    view.subresourceRange = {aspect, 0, 1, 0, 1};
    VkImageView v = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkCreateImageView(dev, &view, nullptr, &v), "vkCreateImageView"); !s)
        return s.error();
    out.view = UniqueImageView(dev, v);
    return out;
}

Result<Commands> createCommands(const Device& d) {
    VkDevice dev = d.device.get();
    Commands c;
    VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = d.family;
    VkCommandPool p = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkCreateCommandPool(dev, &pool, nullptr, &p), "vkCreateCommandPool"); !s)
        return s.error();
    c.pool = gpu::UniqueCommandPool(dev, p);
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = p;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    if (auto s = gpu::check(vkAllocateCommandBuffers(dev, &alloc, &c.buffer),
                            "vkAllocateCommandBuffers");
        !s)
        return s.error();
    VkFenceCreateInfo fence{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence f = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkCreateFence(dev, &fence, nullptr, &f), "vkCreateFence"); !s)
        return s.error();
    c.fence = gpu::UniqueFence(dev, f);
    return c;
}

Status begin(const Commands& c) {
    if (auto s = gpu::check(vkResetCommandBuffer(c.buffer, 0), "vkResetCommandBuffer"); !s) return s;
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
