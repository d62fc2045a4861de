// The renderer's Vulkan objects with owners (vqm::gpu's Unique handles), and the buffers and
// images it allocates, each with its own memory.
#pragma once

#include <cstddef>
#include <cstdint>

#include "device.hpp"
#include "vqm/gpu/vk.hpp"

namespace vqm::render::detail {

using UniqueImage = gpu::Unique<VkDevice, VkImage, vkDestroyImage>;
using UniqueImageView = gpu::Unique<VkDevice, VkImageView, vkDestroyImageView>;
using UniqueRenderPass = gpu::Unique<VkDevice, VkRenderPass, vkDestroyRenderPass>;
using UniqueFramebuffer = gpu::Unique<VkDevice, VkFramebuffer, vkDestroyFramebuffer>;

// vkCreate*(device, &info, nullptr, &handle) (or vkAllocateMemory), checked, into its owner U:
// one place for the create-check-own steps of every object the renderer makes.
template <typename U, typename Create, typename Info>
Result<U> createOwned(VkDevice device, Create create, const Info& info, const char* call) {
    decltype(U().get()) handle = VK_NULL_HANDLE;
    if (auto s = gpu::check(create(device, &info, nullptr, &handle), call); !s) return s.error();
    return U(device, handle);
}

// A buffer and its memory (memory first: destroyed after the buffer). Host-visible buffers are
// host-coherent and mapped for their whole life.
struct OwnedBuffer {
    gpu::UniqueDeviceMemory memory;
    gpu::UniqueBuffer buffer;
    VkDeviceSize bytes = 0;
    std::byte* mapped = nullptr;
};

enum class Memory { device, host };  // device-local; host-visible + coherent (mapped)

// Errors: Errc::unsupported (no fitting memory type), Errc::device.
Result<OwnedBuffer> createBuffer(const Device& d, VkDeviceSize bytes, VkBufferUsageFlags usage,
                                 Memory memory);

// A 2D image of one mip level and layer, device-local, with a view of `aspect`.
struct OwnedImage {
    gpu::UniqueDeviceMemory memory;
    UniqueImage image;
    UniqueImageView view;
};
Result<OwnedImage> createImage(const Device& d, std::uint32_t width, std::uint32_t height,
                               VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect);

// A primary command buffer from a resettable pool, the fence its submissions signal, and two
// timestamp queries (absent when the family writes none).
struct Commands {
    gpu::UniqueCommandPool pool;
    VkCommandBuffer buffer = VK_NULL_HANDLE;  // freed with the pool
    gpu::UniqueFence fence;
    gpu::UniqueQueryPool timestamps;
};
Result<Commands> createCommands(const Device& d);
// Begins c.buffer for one submission (resetting it).
Status begin(const Commands& c);
// Ends, submits on d.queue, waits for the fence and resets it.
Status submitAndWait(const Device& d, const Commands& c);

}  // namespace vqm::render::detail
