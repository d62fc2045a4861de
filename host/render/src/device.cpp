#include "device.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstring>
#include <vector>

namespace vqm::render::detail {

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr VkQueueFlags kFamilyFlags = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;

VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                         VkDebugUtilsMessageTypeFlagsEXT /*types*/,
                                         const VkDebugUtilsMessengerCallbackDataEXT* data,
                                         void* user) {
    try {  // called by the layer through C: nothing may escape
        gpu::ValidationMessage m;
        m.severity = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)
                         ? gpu::ValidationMessage::Severity::error
                         : gpu::ValidationMessage::Severity::warning;
        if (data != nullptr && data->pMessageIdName != nullptr) m.id = data->pMessageIdName;
        if (data != nullptr && data->pMessage != nullptr) m.text = data->pMessage;
        auto* messages = static_cast<Messages*>(user);
        if (messages->sink) messages->sink(m);
    } catch (...) {
    }
    return VK_FALSE;
}

VkDebugUtilsMessengerCreateInfoEXT messengerInfo(Messages* messages) {
    VkDebugUtilsMessengerCreateInfoEXT info{
        VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = &onMessage;
    info.pUserData = messages;
    return info;
}

bool layerAvailable() {
    std::uint32_t n = 0;
    if (vkEnumerateInstanceLayerProperties(&n, nullptr) < 0) return false;
    std::vector<VkLayerProperties> layers(n);
    if (vkEnumerateInstanceLayerProperties(&n, layers.data()) < 0) return false;
    return std::any_of(layers.begin(), layers.end(), [](const VkLayerProperties& l) {
        return std::strcmp(l.layerName, kValidationLayer) == 0;
    });
}

Result<gpu::UniqueInstance> createInstance(const RendererOptions& options, Messages* messages) {
    if (auto s = gpu::loadVulkan(); !s) return s.error();
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "vqm render";
    app.pEngineName = "vqm render";
    app.apiVersion = VK_API_VERSION_1_1;
    std::vector<const char*> layers, extensions;
    const VkDebugUtilsMessengerCreateInfoEXT debug = messengerInfo(messages);
    const VkValidationFeatureEnableEXT sync =
        VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    if (options.validation) {
        if (!layerAvailable())
            return makeError(Errc::unsupported, std::string("validation was asked for but ") +
                                                    kValidationLayer + " is not installed");
        layers.push_back(kValidationLayer);
        extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        info.pNext = &debug;  // messages from vkCreateInstance and vkDestroyInstance too
        if (options.synchronizationValidation) {
            extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
            features.enabledValidationFeatureCount = 1;
            features.pEnabledValidationFeatures = &sync;
            features.pNext = &debug;
            info.pNext = &features;
        }
    }
    info.pApplicationInfo = &app;
    info.enabledLayerCount = std::uint32_t(layers.size());
    info.ppEnabledLayerNames = layers.data();
    info.enabledExtensionCount = std::uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    VkInstance instance = VK_NULL_HANDLE;
    const VkResult r = vkCreateInstance(&info, nullptr, &instance);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
        return makeError(Errc::device, std::string("no Vulkan driver found: is mesa-vulkan-drivers "
                                                   "(lavapipe) installed? (vkCreateInstance: ") +
                                           gpu::vkResultName(r) + ")");
    if (auto s = gpu::check(r, "vkCreateInstance"); !s) return s.error();
    gpu::loadVulkanInstance(instance);
    return gpu::UniqueInstance(instance);
}

// The first queue family with graphics and compute (UINT32_MAX when none), and its timestamp bits.
std::uint32_t graphicsComputeFamily(VkPhysicalDevice pd, std::uint32_t* timestampBits = nullptr) {
    std::uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
    std::vector<VkQueueFamilyProperties> families(n);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, families.data());
    for (std::uint32_t i = 0; i < n; ++i)
        if ((families[i].queueFlags & kFamilyFlags) == kFamilyFlags && families[i].queueCount > 0) {
            if (timestampBits != nullptr) *timestampBits = families[i].timestampValidBits;
            return i;
        }
    return UINT32_MAX;
}

int rank(VkPhysicalDeviceType t) {
    switch (t) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
            return 4;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
            return 3;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
            return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU:
            return 1;
        default:
            return 0;
    }
}

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// Whether device `index` named `name` is the one `selector` asks for (ranking aside).
bool matches(const std::string& selector, std::uint32_t index, const std::string& name) {
    if (selector == "auto") return true;
    std::uint32_t wanted = 0;
    const char* end = selector.data() + selector.size();
    const auto [ptr, ec] = std::from_chars(selector.data(), end, wanted);
    if (ec == std::errc() && ptr == end) return wanted == index;
    return lower(name).find(lower(selector)) != std::string::npos;
}

Status pickDevice(Device& d, const std::string& selector) {
    std::uint32_t n = 0;
    if (auto s = gpu::check(vkEnumeratePhysicalDevices(d.instance.get(), &n, nullptr),
                            "vkEnumeratePhysicalDevices");
        !s)
        return s;
    std::vector<VkPhysicalDevice> pds(n);
    if (auto s = gpu::check(vkEnumeratePhysicalDevices(d.instance.get(), &n, pds.data()),
                            "vkEnumeratePhysicalDevices");
        !s)
        return s;
    int best = -1;
    for (std::uint32_t i = 0; i < n; ++i) {
        VkPhysicalDeviceProperties p{};
        vkGetPhysicalDeviceProperties(pds[i], &p);
        if (!matches(selector, i, p.deviceName) || graphicsComputeFamily(pds[i]) == UINT32_MAX ||
            p.apiVersion < VK_API_VERSION_1_1 || rank(p.deviceType) <= best)
            continue;
        best = rank(p.deviceType);
        d.physical = pds[i];
        d.name = p.deviceName;
        d.timestampPeriodNs = double(p.limits.timestampPeriod);
    }
    if (best < 0)
        return makeError(Errc::device,
                         "no Vulkan 1.1 device with a graphics + compute queue "
                         "matches --device " +
                             selector + " (is mesa-vulkan-drivers (lavapipe) installed?)");
    d.family = graphicsComputeFamily(d.physical, &d.timestampBits);
    vkGetPhysicalDeviceMemoryProperties(d.physical, &d.memory);
    return {};
}

Status createLogicalDevice(Device& d) {
    const float priority = 1.0f;
    const VkDeviceQueueCreateInfo queue{.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO,
                                        .queueFamilyIndex = d.family,
                                        .queueCount = 1,
                                        .pQueuePriorities = &priority};
    const VkDeviceCreateInfo info{.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO,
                                  .queueCreateInfoCount = 1,
                                  .pQueueCreateInfos = &queue};
    VkDevice device = VK_NULL_HANDLE;
    if (auto s = gpu::check(vkCreateDevice(d.physical, &info, nullptr, &device), "vkCreateDevice");
        !s)
        return s;
    d.device = gpu::UniqueDevice(device);
    vkGetDeviceQueue(device, d.family, 0, &d.queue);
    return {};
}

}  // namespace

Messenger::Messenger(VkInstance instance, VkDebugUtilsMessengerEXT m) noexcept
    : instance_(instance), messenger_(m) {}

Messenger& Messenger::operator=(Messenger&& o) noexcept {
    if (this != &o) {
        reset();
        instance_ = std::exchange(o.instance_, VK_NULL_HANDLE);
        messenger_ = std::exchange(o.messenger_, VK_NULL_HANDLE);
    }
    return *this;
}

void Messenger::reset() noexcept {
    if (messenger_ == VK_NULL_HANDLE) return;
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy != nullptr) destroy(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
}

Result<Device> openDevice(const RendererOptions& options) {
    Device d;
    d.messages = std::make_unique<Messages>();
    d.messages->sink = options.onValidationMessage;
    auto instance = createInstance(options, d.messages.get());
    if (!instance) return instance.error();
    d.instance = std::move(*instance);
    if (options.validation) {
        auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(d.instance.get(), "vkCreateDebugUtilsMessengerEXT"));
        if (create == nullptr)
            return makeError(Errc::unsupported, "VK_EXT_debug_utils has no messenger functions");
        const VkDebugUtilsMessengerCreateInfoEXT info = messengerInfo(d.messages.get());
        VkDebugUtilsMessengerEXT m = VK_NULL_HANDLE;
        if (auto s = gpu::check(create(d.instance.get(), &info, nullptr, &m),
                                "vkCreateDebugUtilsMessengerEXT");
            !s)
            return s.error();
        d.messenger = Messenger(d.instance.get(), m);
    }
    if (auto s = pickDevice(d, options.device); !s) return s.error();
    if (auto s = createLogicalDevice(d); !s) return s.error();
    return d;
}

std::uint32_t findMemoryType(const VkPhysicalDeviceMemoryProperties& memory, std::uint32_t typeBits,
                             VkMemoryPropertyFlags flags) {
    for (std::uint32_t i = 0; i < memory.memoryTypeCount; ++i)
        if ((typeBits & (1u << i)) != 0 && (memory.memoryTypes[i].propertyFlags & flags) == flags)
            return i;
    return UINT32_MAX;
}

}  // namespace vqm::render::detail
