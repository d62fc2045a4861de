// Buffers that own their memory: one VkBuffer with its own VkDeviceMemory, freed together.
// Host-visible memory is mapped for the buffer's whole life.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "vqm/gpu/context.hpp"
#include "vqm/gpu/vk.hpp"
#include "vqm/result.hpp"

namespace vqm::gpu {

enum class MemoryUse {
    device,    // device-local, not mapped: the shader's buffers on the staging path
    upload,    // host-visible, written by the host, read by copies (staging in)
    readback,  // host-visible, host-cached where possible: written by copies, read by the host
    shared,    // device-local AND host-visible (unified memory), cached where possible, mapped:
               // the shader's buffers on the direct path
};

class Buffer {
  public:
    // A buffer of `bytes` (> 0) for `usage`, in a memory type that fits `use`. Fails with
    // Errc::unsupported when the device has no such memory type, Errc::device when Vulkan fails.
    static Result<Buffer> create(const Context& context, VkDeviceSize bytes,
                                 VkBufferUsageFlags usage, MemoryUse use);

    Buffer() = default;
    Buffer(Buffer&& other) noexcept { *this = std::move(other); }
    Buffer& operator=(Buffer&& other) noexcept {
        if (this != &other) {
            buffer_ = std::move(other.buffer_);
            memory_ = std::move(other.memory_);
            size_ = std::exchange(other.size_, 0);
            allocationSize_ = std::exchange(other.allocationSize_, 0);
            atom_ = std::exchange(other.atom_, 1);
            mapped_ = std::exchange(other.mapped_, nullptr);
            coherent_ = std::exchange(other.coherent_, true);
        }
        return *this;
    }

    VkBuffer handle() const noexcept { return buffer_.get(); }
    VkDeviceSize size() const noexcept { return size_; }
    explicit operator bool() const noexcept { return static_cast<bool>(buffer_); }
    // The mapped memory, or nullptr when the buffer is not host-visible.
    std::byte* mapped() const noexcept { return mapped_; }
    bool hostCoherent() const noexcept { return coherent_; }

    // Makes host writes to [offset, offset + bytes) visible to the device (no-op when coherent).
    // Ranges are widened to the device's nonCoherentAtomSize.
    Status flush(VkDeviceSize offset, VkDeviceSize bytes) const;
    // Makes device writes to [offset, offset + bytes) visible to the host (no-op when coherent);
    // call after the fence of the submission that wrote them.
    Status invalidate(VkDeviceSize offset, VkDeviceSize bytes) const;

  private:
    VkMappedMemoryRange range(VkDeviceSize offset, VkDeviceSize bytes) const;

    // Memory first: members are destroyed in reverse order, so the buffer goes before its memory.
    UniqueDeviceMemory memory_;
    UniqueBuffer buffer_;
    VkDeviceSize size_ = 0;
    VkDeviceSize allocationSize_ = 0;
    VkDeviceSize atom_ = 1;
    std::byte* mapped_ = nullptr;
    bool coherent_ = true;
};

}  // namespace vqm::gpu
