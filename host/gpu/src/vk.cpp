#include "vqm/gpu/vk.hpp"

#include <dlfcn.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <string>

namespace vqm::gpu {

const char* vkResultName(VkResult result) noexcept {
    switch (result) {
        case VK_SUCCESS:
            return "VK_SUCCESS";
        case VK_NOT_READY:
            return "VK_NOT_READY";
        case VK_TIMEOUT:
            return "VK_TIMEOUT";
        case VK_EVENT_SET:
            return "VK_EVENT_SET";
        case VK_EVENT_RESET:
            return "VK_EVENT_RESET";
        case VK_INCOMPLETE:
            return "VK_INCOMPLETE";
        case VK_ERROR_OUT_OF_HOST_MEMORY:
            return "VK_ERROR_OUT_OF_HOST_MEMORY";
        case VK_ERROR_OUT_OF_DEVICE_MEMORY:
            return "VK_ERROR_OUT_OF_DEVICE_MEMORY";
        case VK_ERROR_INITIALIZATION_FAILED:
            return "VK_ERROR_INITIALIZATION_FAILED";
        case VK_ERROR_DEVICE_LOST:
            return "VK_ERROR_DEVICE_LOST";
        case VK_ERROR_MEMORY_MAP_FAILED:
            return "VK_ERROR_MEMORY_MAP_FAILED";
        case VK_ERROR_LAYER_NOT_PRESENT:
            return "VK_ERROR_LAYER_NOT_PRESENT";
        case VK_ERROR_EXTENSION_NOT_PRESENT:
            return "VK_ERROR_EXTENSION_NOT_PRESENT";
        case VK_ERROR_FEATURE_NOT_PRESENT:
            return "VK_ERROR_FEATURE_NOT_PRESENT";
        case VK_ERROR_INCOMPATIBLE_DRIVER:
            return "VK_ERROR_INCOMPATIBLE_DRIVER";
        case VK_ERROR_TOO_MANY_OBJECTS:
            return "VK_ERROR_TOO_MANY_OBJECTS";
        case VK_ERROR_FORMAT_NOT_SUPPORTED:
            return "VK_ERROR_FORMAT_NOT_SUPPORTED";
        case VK_ERROR_FRAGMENTED_POOL:
            return "VK_ERROR_FRAGMENTED_POOL";
        case VK_ERROR_UNKNOWN:
            return "VK_ERROR_UNKNOWN";
        case VK_ERROR_OUT_OF_POOL_MEMORY:
            return "VK_ERROR_OUT_OF_POOL_MEMORY";
        case VK_ERROR_INVALID_EXTERNAL_HANDLE:
            return "VK_ERROR_INVALID_EXTERNAL_HANDLE";
        case VK_ERROR_FRAGMENTATION:
            return "VK_ERROR_FRAGMENTATION";
        case VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS:
            return "VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS";
        case VK_PIPELINE_COMPILE_REQUIRED:
            return "VK_PIPELINE_COMPILE_REQUIRED";
        case VK_ERROR_SURFACE_LOST_KHR:
            return "VK_ERROR_SURFACE_LOST_KHR";
        case VK_ERROR_NATIVE_WINDOW_IN_USE_KHR:
            return "VK_ERROR_NATIVE_WINDOW_IN_USE_KHR";
        case VK_SUBOPTIMAL_KHR:
            return "VK_SUBOPTIMAL_KHR";
        case VK_ERROR_OUT_OF_DATE_KHR:
            return "VK_ERROR_OUT_OF_DATE_KHR";
        case VK_ERROR_INCOMPATIBLE_DISPLAY_KHR:
            return "VK_ERROR_INCOMPATIBLE_DISPLAY_KHR";
        case VK_ERROR_VALIDATION_FAILED_EXT:
            return "VK_ERROR_VALIDATION_FAILED_EXT";
        case VK_ERROR_INVALID_SHADER_NV:
            return "VK_ERROR_INVALID_SHADER_NV";
        case VK_ERROR_INVALID_DRM_FORMAT_MODIFIER_PLANE_LAYOUT_EXT:
            return "VK_ERROR_INVALID_DRM_FORMAT_MODIFIER_PLANE_LAYOUT_EXT";
        case VK_ERROR_NOT_PERMITTED_KHR:
            return "VK_ERROR_NOT_PERMITTED_KHR";
        case VK_ERROR_FULL_SCREEN_EXCLUSIVE_MODE_LOST_EXT:
            return "VK_ERROR_FULL_SCREEN_EXCLUSIVE_MODE_LOST_EXT";
        case VK_THREAD_IDLE_KHR:
            return "VK_THREAD_IDLE_KHR";
        case VK_THREAD_DONE_KHR:
            return "VK_THREAD_DONE_KHR";
        case VK_OPERATION_DEFERRED_KHR:
            return "VK_OPERATION_DEFERRED_KHR";
        case VK_OPERATION_NOT_DEFERRED_KHR:
            return "VK_OPERATION_NOT_DEFERRED_KHR";
        case VK_ERROR_COMPRESSION_EXHAUSTED_EXT:
            return "VK_ERROR_COMPRESSION_EXHAUSTED_EXT";
        default:
            break;
    }
    return nullptr;
}

Errc errcOf(VkResult result) noexcept {
    switch (result) {
        case VK_ERROR_OUT_OF_DEVICE_MEMORY:
            return Errc::out_of_device_memory;
        case VK_ERROR_DEVICE_LOST:
            return Errc::device_lost;
        case VK_ERROR_INCOMPATIBLE_DRIVER:
            return Errc::no_vulkan;
        default:
            return Errc::device;
    }
}

Status check(VkResult result, const char* call) {
    if (result >= 0) return {};
    const char* name = vkResultName(result);
    Error e = makeError(
        errcOf(result),
        std::string(call) + " failed: " +
            (name != nullptr ? std::string(name)
                             : "VkResult(" + std::to_string(static_cast<int>(result)) + ")"));
    e.vkResult = static_cast<std::int32_t>(result);
    return e;
}

namespace {
std::atomic<std::uint64_t> creations{0};
}  // namespace

std::uint64_t creationCount() noexcept {
    return creations.load();
}
void countCreation() noexcept {
    creations.fetch_add(1);
}

namespace {
std::mutex loadMutex;
bool loadTried = false;
Status loaded;
}  // namespace

Status loadVulkan() {
    std::lock_guard lock(loadMutex);
    if (loadTried) return loaded;
    loadTried = true;
    [] {
        const char* override = std::getenv("VQM_VULKAN_LOADER");
        const std::string library = override != nullptr && *override ? override : "libvulkan.so.1";
        // The handle stays open for the life of the process, as the loader expects.
        void* handle = dlopen(library.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (handle == nullptr) {
            const char* why = dlerror();
            loaded = makeError(Errc::no_vulkan,
                               "the Vulkan loader " + library + " could not be loaded (" +
                                   (why != nullptr ? why : "not found") +
                                   "): install libvulkan1, and mesa-vulkan-drivers for lavapipe");
            return;
        }
        auto* getInstanceProcAddr =
            reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(handle, "vkGetInstanceProcAddr"));
        if (getInstanceProcAddr == nullptr) {
            loaded =
                makeError(Errc::no_vulkan,
                          library + " has no vkGetInstanceProcAddr: it is not a Vulkan loader");
            return;
        }
        volkInitializeCustom(getInstanceProcAddr);
    }();
    return loaded;
}

Status adoptVulkan(PFN_vkGetInstanceProcAddr getInstanceProcAddr, VkInstance instance) {
    std::lock_guard lock(loadMutex);
    if (vkGetInstanceProcAddr == nullptr) {
        volkInitializeCustom(getInstanceProcAddr);
        loadTried = true;
        loaded = {};
    } else if (vkGetInstanceProcAddr != getInstanceProcAddr) {
        return makeError(Errc::unsupported,
                         "vqm already loaded Vulkan through another vkGetInstanceProcAddr than the "
                         "caller's: one process, one Vulkan loader");
    }
    // The loader's trampolines dispatch on the handle, so one set serves every instance and device.
    if (vkCreateDevice == nullptr) volkLoadInstance(instance);
    return {};
}

void loadVulkanInstance(VkInstance instance) {
    volkLoadInstance(instance);
}

}  // namespace vqm::gpu
