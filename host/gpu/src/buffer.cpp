#include "vqm/gpu/buffer.hpp"

#include <atomic>
#include <cstdlib>
#include <string>

namespace vqm::gpu {
namespace {

const char* useName(MemoryUse use) {
    switch (use) {
        case MemoryUse::device:
            return "device-local";
        case MemoryUse::upload:
            return "host-visible (upload)";
        case MemoryUse::readback:
            return "host-visible (readback)";
        case MemoryUse::shared:
            return "device-local and host-visible";
    }
    return "?";
}

// The memory type for `use` among those `typeBits` allows: the required flags, and among those
// the most preferred flags (ties: the lowest index, as the spec orders types by performance).
std::uint32_t pickMemoryType(const VkPhysicalDeviceMemoryProperties& mem, std::uint32_t typeBits,
                             MemoryUse use) {
    VkMemoryPropertyFlags required = 0, preferred = 0, avoided = 0;
    switch (use) {
        case MemoryUse::device:
            required = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
            avoided = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;  // keep the BAR window for those who map
            break;
        case MemoryUse::upload:
            required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
            preferred = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
            avoided = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;  // host memory; the copy crosses the bus
            break;
        case MemoryUse::readback:
            required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
            preferred = VK_MEMORY_PROPERTY_HOST_CACHED_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
            avoided = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
            break;
        case MemoryUse::shared:
            required = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
            preferred = VK_MEMORY_PROPERTY_HOST_CACHED_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
            break;
    }
    std::uint32_t best = UINT32_MAX;
    int bestScore = -1;
    for (std::uint32_t i = 0; i < mem.memoryTypeCount; ++i) {
        if ((typeBits & (1u << i)) == 0) continue;
        const VkMemoryPropertyFlags f = mem.memoryTypes[i].propertyFlags;
        if ((f & required) != required) continue;
        if (f & VK_MEMORY_PROPERTY_PROTECTED_BIT) continue;
        int score = 0;
        if (f & preferred & VK_MEMORY_PROPERTY_HOST_CACHED_BIT) score += 4;
        if (f & preferred & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT) score += 2;
        if ((f & avoided) == 0) score += 8;
        if (score > bestScore) {
            bestScore = score;
            best = i;
        }
    }
    return best;
}

// vkAllocateMemory, with a test hook for the fault tests (tests/test_faults.cpp): with
// VQM_TEST_FAIL_DEVICE_ALLOCATION=N in the environment the first N allocations of the process
// reach the driver and every later one reports VK_ERROR_OUT_OF_DEVICE_MEMORY, as a device out of
// memory would. Unset (always, outside the tests) it costs one getenv per buffer.
VkResult allocateMemory(VkDevice device, const VkMemoryAllocateInfo& info, VkDeviceMemory* memory) {
    static std::atomic<long> allocations{0};
    if (const char* limit = std::getenv("VQM_TEST_FAIL_DEVICE_ALLOCATION");
        limit != nullptr && *limit != '\0' && allocations.fetch_add(1) >= std::atol(limit))
        return VK_ERROR_OUT_OF_DEVICE_MEMORY;
    return vkAllocateMemory(device, &info, nullptr, memory);
}

}  // namespace

Result<Buffer> Buffer::create(const Context& context, VkDeviceSize bytes, VkBufferUsageFlags usage,
                              MemoryUse use) {
    if (bytes == 0) return makeError(Errc::invalid_argument, "a buffer of 0 bytes");
    countCreation();
    const VkDevice device = context.device();
    Buffer b;
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = bytes;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VkBuffer buffer = VK_NULL_HANDLE;
    if (auto s = check(vkCreateBuffer(device, &info, nullptr, &buffer), "vkCreateBuffer"); !s)
        return s.error();
    b.buffer_ = UniqueBuffer(device, buffer);

    VkMemoryRequirements req{};
    vkGetBufferMemoryRequirements(device, buffer, &req);
    const auto& mem = context.memoryProperties();
    const std::uint32_t type = pickMemoryType(mem, req.memoryTypeBits, use);
    if (type == UINT32_MAX)
        return makeError(Errc::unsupported, std::string("the device has no ") + useName(use) +
                                                " memory type for a buffer of " +
                                                std::to_string(bytes) + " bytes");
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = type;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    if (auto s = check(allocateMemory(device, alloc, &memory), "vkAllocateMemory"); !s)
        return s.error();
    b.memory_ = UniqueDeviceMemory(device, memory);
    if (auto s = check(vkBindBufferMemory(device, buffer, memory, 0), "vkBindBufferMemory"); !s)
        return s.error();

    b.size_ = bytes;
    b.allocationSize_ = req.size;
    b.atom_ = context.limits().nonCoherentAtomSize;
    const VkMemoryPropertyFlags flags = mem.memoryTypes[type].propertyFlags;
    b.coherent_ = (flags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT) != 0;
    // Device buffers stay unmapped even where their memory happens to be host-visible (lavapipe).
    if ((flags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) && use != MemoryUse::device) {
        void* p = nullptr;
        if (auto s = check(vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, &p), "vkMapMemory"); !s)
            return s.error();
        b.mapped_ = static_cast<std::byte*>(p);
    }
    return b;
}

VkMappedMemoryRange Buffer::range(VkDeviceSize offset, VkDeviceSize bytes) const {
    // Offsets must be multiples of nonCoherentAtomSize, and so must sizes unless the range
    // reaches the end of the allocation.
    const VkDeviceSize atom = atom_ == 0 ? 1 : atom_;
    const VkDeviceSize begin = offset / atom * atom;
    const VkDeviceSize end = (offset + bytes + atom - 1) / atom * atom;
    VkMappedMemoryRange r{VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE};
    r.memory = memory_.get();
    r.offset = begin;
    r.size = end >= allocationSize_ ? VK_WHOLE_SIZE : end - begin;
    return r;
}

Status Buffer::flush(VkDeviceSize offset, VkDeviceSize bytes) const {
    if (coherent_ || mapped_ == nullptr || bytes == 0) return {};
    const VkMappedMemoryRange r = range(offset, bytes);
    return check(vkFlushMappedMemoryRanges(memory_.parent(), 1, &r), "vkFlushMappedMemoryRanges");
}

Status Buffer::invalidate(VkDeviceSize offset, VkDeviceSize bytes) const {
    if (coherent_ || mapped_ == nullptr || bytes == 0) return {};
    const VkMappedMemoryRange r = range(offset, bytes);
    return check(vkInvalidateMappedMemoryRanges(memory_.parent(), 1, &r),
                 "vkInvalidateMappedMemoryRanges");
}

}  // namespace vqm::gpu
