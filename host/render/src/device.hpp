// The renderer's own instance and device: what an engine opens for itself.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "vqm/gpu/vk.hpp"
#include "vqm/render/renderer.hpp"

namespace vqm::render::detail {

// Messages go to options.onValidationMessage; the state outlives the instance's messenger.
struct Messages {
    std::function<void(const gpu::ValidationMessage&)> sink;
};

// A VK_EXT_debug_utils messenger (its functions come from vkGetInstanceProcAddr).
class Messenger {
  public:
    Messenger() = default;
    Messenger(VkInstance instance, VkDebugUtilsMessengerEXT m) noexcept;
    Messenger(const Messenger&) = delete;
    Messenger& operator=(const Messenger&) = delete;
    Messenger(Messenger&& o) noexcept { *this = std::move(o); }
    Messenger& operator=(Messenger&& o) noexcept;
    ~Messenger() { reset(); }
    void reset() noexcept;

  private:
    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
};

// Declared parent first: C++ destroys device, messenger, instance, messages in that order.
struct Device {
    std::unique_ptr<Messages> messages;
    gpu::UniqueInstance instance;
    Messenger messenger;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkPhysicalDeviceMemoryProperties memory{};
    std::string name;
    gpu::UniqueDevice device;
    std::uint32_t family = 0;
    std::uint32_t timestampBits = 0;  // of the family; 0: no timestamps
    double timestampPeriodNs = 1.0;
    VkQueue queue = VK_NULL_HANDLE;
};

Result<Device> openDevice(const RendererOptions& options);

// A memory type index with all of `flags` among `typeBits`; UINT32_MAX when none.
std::uint32_t findMemoryType(const VkPhysicalDeviceMemoryProperties& memory, std::uint32_t typeBits,
                             VkMemoryPropertyFlags flags);

}  // namespace vqm::render::detail
