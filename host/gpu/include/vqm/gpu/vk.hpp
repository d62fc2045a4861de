// The Vulkan C API with owners: move-only RAII handles, and the one place where a VkResult becomes
// a vqm::Error. Plain C API rather than vulkan_raii.hpp on purpose: it compiles in a fraction of
// the time, and the handful of objects vqm creates do not need more.
//
// The Vulkan functions come from volk (Debian libvulkan-volk-dev), which loads libvulkan.so.1 at
// run time: a machine without the Vulkan loader gets a clear error from loadVulkan() instead of
// a program that cannot start. Nothing in vqm links the loader.
//
// Contract for every handle here: it owns at most one Vulkan object, destroys it exactly once
// (in its destructor or reset()), is movable and not copyable, and a moved-from handle is empty.
// Objects must be destroyed before their parent: declare members parent first, so that C++
// destroys them in reverse order of creation.
#pragma once

#include <cstdint>
#include <utility>

#include <volk.h>

#include "vqm/result.hpp"

namespace vqm::gpu {

// "VK_ERROR_OUT_OF_DEVICE_MEMORY" for VK_ERROR_OUT_OF_DEVICE_MEMORY; nullptr for a value this
// build does not know (check() then writes "VkResult(<n>)").
const char* vkResultName(VkResult result) noexcept;

// The Errc of a failed VkResult: out_of_device_memory, device_lost, no_vulkan
// (VK_ERROR_INCOMPATIBLE_DRIVER), else device.
Errc errcOf(VkResult result) noexcept;

// The single VkResult check (in the manner of VMA's guard): a negative result is an error that
// names the call, e.g. "vkCreateBuffer failed: VK_ERROR_OUT_OF_DEVICE_MEMORY", with the code
// errcOf(result) and Error::vkResult = result. Non-negative results (VK_SUCCESS, and the status
// values VK_TIMEOUT, VK_NOT_READY, VK_INCOMPLETE) are success here: a caller that cares about
// them tests the VkResult itself.
Status check(VkResult result, const char* call);

// Loads the Vulkan loader (libvulkan.so.1, or the file named by $VQM_VULKAN_LOADER) and its
// global functions once per process; later calls return the first result. Errc::no_vulkan with
// a message naming the library when it is missing. Thread-safe.
Status loadVulkan();
// For a context over the caller's objects: when vqm has not loaded Vulkan yet, loads it through
// the caller's `getInstanceProcAddr` (no library opened) and the instance- and device-level
// functions through `instance`. Errc::unsupported when vqm already uses another
// vkGetInstanceProcAddr. Thread-safe.
Status adoptVulkan(PFN_vkGetInstanceProcAddr getInstanceProcAddr, VkInstance instance);
// After vkCreateInstance: loads the instance- and device-level functions through
// vkGetInstanceProcAddr (loader trampolines, valid for every instance and device).
void loadVulkanInstance(VkInstance instance);

// How many device objects vqm has created in this process (buffers with their memory,
// descriptor pools and sets, pipelines, command pools and fences, query pools), for tests and
// benchmarks that check a steady frame creates none. countCreation() adds one.
std::uint64_t creationCount() noexcept;
void countCreation() noexcept;

// A handle destroyed with Destroy(parent, handle, allocator): every non-dispatchable object of
// a VkDevice or VkInstance. Destroy is a reference to volk's function pointer, read at the call.
template <typename Parent, typename Handle, auto& Destroy>
class Unique {
  public:
    Unique() = default;
    Unique(Parent parent, Handle handle) noexcept : parent_(parent), handle_(handle) {}
    Unique(const Unique&) = delete;
    Unique& operator=(const Unique&) = delete;
    Unique(Unique&& other) noexcept
        : parent_(std::exchange(other.parent_, Parent{})),
          handle_(std::exchange(other.handle_, Handle{})) {}
    Unique& operator=(Unique&& other) noexcept {
        if (this != &other) {
            reset();
            parent_ = std::exchange(other.parent_, Parent{});
            handle_ = std::exchange(other.handle_, Handle{});
        }
        return *this;
    }
    ~Unique() { reset(); }

    Handle get() const noexcept { return handle_; }
    Parent parent() const noexcept { return parent_; }
    explicit operator bool() const noexcept { return handle_ != VK_NULL_HANDLE; }
    void reset() noexcept {
        if (handle_ != VK_NULL_HANDLE) Destroy(parent_, handle_, nullptr);
        handle_ = VK_NULL_HANDLE;
        parent_ = Parent{};
    }

  private:
    Parent parent_{};
    Handle handle_{};
};

// A handle destroyed with Destroy(handle, allocator): VkInstance and VkDevice.
template <typename Handle, auto& Destroy>
class UniqueRoot {
  public:
    UniqueRoot() = default;
    explicit UniqueRoot(Handle handle) noexcept : handle_(handle) {}
    UniqueRoot(const UniqueRoot&) = delete;
    UniqueRoot& operator=(const UniqueRoot&) = delete;
    UniqueRoot(UniqueRoot&& other) noexcept : handle_(std::exchange(other.handle_, Handle{})) {}
    UniqueRoot& operator=(UniqueRoot&& other) noexcept {
        if (this != &other) {
            reset();
            handle_ = std::exchange(other.handle_, Handle{});
        }
        return *this;
    }
    ~UniqueRoot() { reset(); }

    Handle get() const noexcept { return handle_; }
    explicit operator bool() const noexcept { return handle_ != VK_NULL_HANDLE; }
    void reset() noexcept {
        if (handle_ != VK_NULL_HANDLE) Destroy(handle_, nullptr);
        handle_ = VK_NULL_HANDLE;
    }

  private:
    Handle handle_{};
};

using UniqueInstance = UniqueRoot<VkInstance, vkDestroyInstance>;
using UniqueDevice = UniqueRoot<VkDevice, vkDestroyDevice>;
using UniqueBuffer = Unique<VkDevice, VkBuffer, vkDestroyBuffer>;
using UniqueDeviceMemory = Unique<VkDevice, VkDeviceMemory, vkFreeMemory>;
using UniqueShaderModule = Unique<VkDevice, VkShaderModule, vkDestroyShaderModule>;
using UniqueDescriptorSetLayout =
    Unique<VkDevice, VkDescriptorSetLayout, vkDestroyDescriptorSetLayout>;
using UniqueDescriptorPool = Unique<VkDevice, VkDescriptorPool, vkDestroyDescriptorPool>;
using UniquePipelineLayout = Unique<VkDevice, VkPipelineLayout, vkDestroyPipelineLayout>;
using UniquePipeline = Unique<VkDevice, VkPipeline, vkDestroyPipeline>;
using UniquePipelineCache = Unique<VkDevice, VkPipelineCache, vkDestroyPipelineCache>;
using UniqueCommandPool = Unique<VkDevice, VkCommandPool, vkDestroyCommandPool>;
using UniqueFence = Unique<VkDevice, VkFence, vkDestroyFence>;
using UniqueQueryPool = Unique<VkDevice, VkQueryPool, vkDestroyQueryPool>;

}  // namespace vqm::gpu
