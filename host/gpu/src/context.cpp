#include "vqm/gpu/context.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <exception>
#include <mutex>
#include <utility>

#include "pipeline_cache.hpp"

namespace vqm::gpu {

const char* deviceTypeName(DeviceType type) noexcept {
    switch (type) {
        case DeviceType::discrete:
            return "discrete";
        case DeviceType::integrated:
            return "integrated";
        case DeviceType::virtual_gpu:
            return "virtual";
        case DeviceType::cpu:
            return "cpu";
        case DeviceType::other:
            return "other";
    }
    return "other";
}

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr const char* kNoDevice =
    "no Vulkan device found: is mesa-vulkan-drivers (lavapipe) installed?";
constexpr std::uint32_t kApiVersion = VK_API_VERSION_1_1;

std::string versionString(std::uint32_t v) {
    return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) +
           "." + std::to_string(VK_API_VERSION_PATCH(v));
}

DeviceType toDeviceType(VkPhysicalDeviceType t) {
    switch (t) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
            return DeviceType::discrete;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
            return DeviceType::integrated;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
            return DeviceType::virtual_gpu;
        case VK_PHYSICAL_DEVICE_TYPE_CPU:
            return DeviceType::cpu;
        default:
            return DeviceType::other;
    }
}

int rank(DeviceType t) {
    switch (t) {
        case DeviceType::discrete:
            return 4;
        case DeviceType::integrated:
            return 3;
        case DeviceType::virtual_gpu:
            return 2;
        case DeviceType::cpu:
            return 1;
        case DeviceType::other:
            return 0;
    }
    return 0;
}

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::vector<VkQueueFamilyProperties> queueFamilies(VkPhysicalDevice pd) {
    std::uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
    std::vector<VkQueueFamilyProperties> families(n);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, families.data());
    return families;
}

// The queue family vqm uses: compute without graphics where there is one (a dedicated compute
// queue), else any family with compute. UINT32_MAX when none.
std::uint32_t pickQueueFamily(VkPhysicalDevice pd, std::uint32_t* timestampBits) {
    const std::vector<VkQueueFamilyProperties> families = queueFamilies(pd);
    const auto n = static_cast<std::uint32_t>(families.size());
    std::uint32_t best = UINT32_MAX;
    for (std::uint32_t i = 0; i < n; ++i) {
        const VkQueueFlags f = families[i].queueFlags;
        if ((f & VK_QUEUE_COMPUTE_BIT) == 0 || families[i].queueCount == 0) continue;
        if (best == UINT32_MAX || ((f & VK_QUEUE_GRAPHICS_BIT) == 0 &&
                                   (families[best].queueFlags & VK_QUEUE_GRAPHICS_BIT) != 0))
            best = i;
    }
    if (timestampBits != nullptr)
        *timestampBits = best == UINT32_MAX ? 0 : families[best].timestampValidBits;
    return best;
}

bool hasDeviceExtension(VkPhysicalDevice pd, const char* name) {
    std::uint32_t n = 0;
    if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr) < 0) return false;
    std::vector<VkExtensionProperties> ext(n);
    if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data()) < 0) return false;
    for (const auto& e : ext)
        if (std::strcmp(e.extensionName, name) == 0) return true;
    return false;
}

DeviceInfo describeDevice(VkPhysicalDevice pd, std::uint32_t index) {
    DeviceInfo d;
    d.index = index;
    VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceProperties basic{};
    vkGetPhysicalDeviceProperties(pd, &basic);
    // The driver properties are core in 1.2; on a 1.1 device only through the extension.
    const bool driverProps = basic.apiVersion >= VK_API_VERSION_1_1 &&
                             (basic.apiVersion >= VK_API_VERSION_1_2 ||
                              hasDeviceExtension(pd, "VK_KHR_driver_properties"));
    if (basic.apiVersion >= VK_API_VERSION_1_1) {
        if (driverProps) props2.pNext = &driver;
        vkGetPhysicalDeviceProperties2(pd, &props2);
    } else {
        props2.properties = basic;
    }
    const VkPhysicalDeviceProperties& p = props2.properties;
    d.name = p.deviceName;
    d.type = toDeviceType(p.deviceType);
    if (driverProps) {
        d.driverName = driver.driverName;
        d.driverInfo = driver.driverInfo;
    }
    d.apiVersion = p.apiVersion;
    d.vendorID = p.vendorID;
    d.deviceID = p.deviceID;
    std::memcpy(d.pipelineCacheUUID, p.pipelineCacheUUID, VK_UUID_SIZE);
    d.maxStorageBufferRange = p.limits.maxStorageBufferRange;
    d.maxComputeWorkGroupCountX = p.limits.maxComputeWorkGroupCount[0];
    d.maxComputeWorkGroupInvocations = p.limits.maxComputeWorkGroupInvocations;
    d.maxComputeWorkGroupSizeX = p.limits.maxComputeWorkGroupSize[0];
    d.timestampPeriod = p.limits.timestampPeriod;

    VkPhysicalDeviceFeatures features{};
    vkGetPhysicalDeviceFeatures(pd, &features);
    d.shaderFloat64 = features.shaderFloat64 == VK_TRUE;

    VkPhysicalDeviceMemoryProperties mem{};
    vkGetPhysicalDeviceMemoryProperties(pd, &mem);
    for (std::uint32_t i = 0; i < mem.memoryHeapCount; ++i)
        d.heaps.push_back({mem.memoryHeaps[i].size,
                           (mem.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) != 0});
    bool sharedType = false;
    for (std::uint32_t i = 0; i < mem.memoryTypeCount; ++i) {
        const VkMemoryPropertyFlags f = mem.memoryTypes[i].propertyFlags;
        const VkMemoryPropertyFlags want =
            VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
        if ((f & want) == want) sharedType = true;
    }
    // A discrete GPU's host-visible device-local memory (a BAR window) is uncached and slow to
    // read back: there the direct path would be a pessimisation, so only unified devices use it.
    d.unifiedMemory = sharedType && (d.type == DeviceType::integrated || d.type == DeviceType::cpu);

    if (p.apiVersion < VK_API_VERSION_1_1)
        d.refusal = "Vulkan " + versionString(p.apiVersion) + " is below the 1.1 that vqm needs";
    else if (pickQueueFamily(pd, nullptr) == UINT32_MAX)
        d.refusal = "no compute queue";
    return d;
}

Result<std::vector<VkPhysicalDevice>> physicalDevices(VkInstance instance) {
    std::uint32_t n = 0;
    if (auto s =
            check(vkEnumeratePhysicalDevices(instance, &n, nullptr), "vkEnumeratePhysicalDevices");
        !s)
        return s.error();
    std::vector<VkPhysicalDevice> pds(n);
    if (auto s = check(vkEnumeratePhysicalDevices(instance, &n, pds.data()),
                       "vkEnumeratePhysicalDevices");
        !s)
        return s.error();
    pds.resize(n);
    if (pds.empty()) return makeError(Errc::no_vulkan, kNoDevice);
    return pds;
}

std::string listDevices(const std::vector<DeviceInfo>& devices) {
    std::string s =
        std::to_string(devices.size()) + (devices.size() == 1 ? " device:" : " devices:");
    for (const auto& d : devices) s += "\n  " + d.describe();
    return s;
}

// A selection failure: the one-line message, and every refused device's reason.
Error noSuitableDevice(std::string message, const std::vector<DeviceInfo>& devices) {
    Error e = makeError(Errc::no_suitable_device, std::move(message));
    for (const auto& d : devices)
        if (!d.refusal.empty())
            e.refusals.push_back("[" + std::to_string(d.index) + "] " + d.name + ": " + d.refusal);
    return e;
}

}  // namespace

Result<std::uint32_t> selectDevice(const DeviceSelector& selector,
                                   const std::vector<DeviceInfo>& devices) {
    using By = DeviceSelector::By;
    if (selector.by == By::index) {
        if (selector.index >= devices.size())
            return noSuitableDevice("device index " + std::to_string(selector.index) +
                                        " does not exist; " + listDevices(devices),
                                    devices);
        const DeviceInfo& d = devices[selector.index];
        if (!d.refusal.empty())
            return noSuitableDevice("device [" + std::to_string(d.index) + "] " + d.name +
                                        " cannot run vqm: " + d.refusal,
                                    devices);
        return d.index;
    }
    const std::string needle = lower(selector.name);
    int bestRank = -1;
    std::uint32_t best = 0;
    for (const auto& d : devices) {
        if (!d.refusal.empty()) continue;
        if (selector.by == By::name && lower(d.name).find(needle) == std::string::npos) continue;
        if (selector.by == By::type && d.type != selector.type) continue;
        if (rank(d.type) > bestRank) {
            bestRank = rank(d.type);
            best = d.index;
        }
    }
    if (bestRank >= 0) return best;
    std::string what;
    if (selector.by == By::name)
        what = "no usable Vulkan device whose name contains \"" + selector.name + "\"";
    else if (selector.by == By::type)
        what = std::string("no usable Vulkan device of type ") + deviceTypeName(selector.type);
    else
        what = "no usable Vulkan device";
    return noSuitableDevice(what + "; " + listDevices(devices), devices);
}

namespace {

bool layerAvailable(const char* name) {
    std::uint32_t n = 0;
    if (vkEnumerateInstanceLayerProperties(&n, nullptr) < 0) return false;
    std::vector<VkLayerProperties> layers(n);
    if (vkEnumerateInstanceLayerProperties(&n, layers.data()) < 0) return false;
    for (const auto& l : layers)
        if (std::strcmp(l.layerName, name) == 0) return true;
    return false;
}

bool instanceExtensionAvailable(const char* layer, const char* name) {
    std::uint32_t n = 0;
    if (vkEnumerateInstanceExtensionProperties(layer, &n, nullptr) < 0) return false;
    std::vector<VkExtensionProperties> ext(n);
    if (vkEnumerateInstanceExtensionProperties(layer, &n, ext.data()) < 0) return false;
    for (const auto& e : ext)
        if (std::strcmp(e.extensionName, name) == 0) return true;
    return false;
}

// VK_EXT_debug_utils is an extension: its functions come from vkGetInstanceProcAddr.
class Messenger {
  public:
    Messenger() = default;
    Messenger(VkInstance instance, VkDebugUtilsMessengerEXT m,
              PFN_vkDestroyDebugUtilsMessengerEXT destroy) noexcept
        : instance_(instance), messenger_(m), destroy_(destroy) {}
    Messenger(const Messenger&) = delete;
    Messenger& operator=(const Messenger&) = delete;
    Messenger& operator=(Messenger&& o) noexcept {
        if (this != &o) {
            reset();
            instance_ = std::exchange(o.instance_, VK_NULL_HANDLE);
            messenger_ = std::exchange(o.messenger_, VK_NULL_HANDLE);
            destroy_ = std::exchange(o.destroy_, nullptr);
        }
        return *this;
    }
    ~Messenger() { reset(); }
    void reset() noexcept {
        if (messenger_ != VK_NULL_HANDLE && destroy_ != nullptr)
            destroy_(instance_, messenger_, nullptr);
        messenger_ = VK_NULL_HANDLE;
    }

  private:
    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    PFN_vkDestroyDebugUtilsMessengerEXT destroy_ = nullptr;
};

}  // namespace

std::string DeviceInfo::describe() const {
    std::string s = "[" + std::to_string(index) + "] " + name + " (" + deviceTypeName(type) +
                    ", Vulkan " + versionString(apiVersion);
    if (!driverName.empty()) s += ", " + driverName + (driverInfo.empty() ? "" : " " + driverInfo);
    s += ")";
    if (!refusal.empty()) s += ": refused, " + refusal;
    return s;
}

struct Context::Impl {
    ContextOptions options;

    mutable std::mutex messagesMutex;
    std::vector<ValidationMessage> messages;

    // Declared parent first: destroyed in reverse (job state, cache, device, messenger, instance).
    UniqueInstance instance;
    Messenger messenger;
    std::vector<DeviceInfo> devices;
    std::uint32_t chosen = 0;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkPhysicalDeviceProperties properties{};
    VkPhysicalDeviceMemoryProperties memory{};
    UniqueDevice device;
    // The handles the jobs use: the owned ones above, or the caller's (adopted, never destroyed).
    VkInstance instanceHandle = VK_NULL_HANDLE;
    VkDevice deviceHandle = VK_NULL_HANDLE;
    bool adopted = false;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t family = 0;
    std::uint32_t timestampBits = 0;
    UniquePipelineCache cache;
    VkPipelineCache cacheHandle = VK_NULL_HANDLE;
    std::filesystem::path cacheFile;
    std::string cacheStatus = "disabled";
    std::uint32_t workgroupSize = 0;
    std::uint64_t maxBindingBytes = 0;
    std::uint32_t maxGroups = 0;
    bool direct = false;
    RunStats last;
    std::vector<std::pair<std::type_index, std::unique_ptr<JobState>>> states;

    Impl() = default;
    Impl(const Impl&) = delete;
    Impl& operator=(const Impl&) = delete;
    ~Impl() {
        // An adopted device's queues are the caller's: only vqm's own submissions are waited for
        // (by their owners, in the job state).
        if (device) vkDeviceWaitIdle(device.get());
        // Job state holds buffers and pipelines of this device: it goes first, newest first.
        while (!states.empty()) states.pop_back();
        try {
            (void)save();
        } catch (...) {  // a destructor reports nothing; savePipelineCache() is the checked way
        }
    }

    Status save() const {
        if (!cache || cacheFile.empty() || adopted) return {};
        std::size_t n = 0;
        if (auto s = check(vkGetPipelineCacheData(deviceHandle, cache.get(), &n, nullptr),
                           "vkGetPipelineCacheData");
            !s)
            return s;
        std::vector<std::uint8_t> data(n);
        if (auto s = check(vkGetPipelineCacheData(deviceHandle, cache.get(), &n, data.data()),
                           "vkGetPipelineCacheData");
            !s)
            return s;
        data.resize(n);
        return detail::savePipelineCache(cacheFile, devices[chosen], data);
    }

    void receive(ValidationMessage m) {
        if (options.onValidationMessage) {
            try {
                options.onValidationMessage(m);
            } catch (...) {  // documented: a throwing callback is ignored
            }
        }
        std::lock_guard lock(messagesMutex);
        messages.push_back(std::move(m));
    }

    static VKAPI_ATTR VkBool32 VKAPI_CALL callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT /*types*/,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                   void* user) {
        // Called by the layer, through C: nothing may escape.
        try {
            ValidationMessage m;
            if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)
                m.severity = ValidationMessage::Severity::error;
            else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT)
                m.severity = ValidationMessage::Severity::warning;
            else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_INFO_BIT_EXT)
                m.severity = ValidationMessage::Severity::info;
            else
                m.severity = ValidationMessage::Severity::verbose;
            if (data != nullptr) {
                if (data->pMessageIdName != nullptr) m.id = data->pMessageIdName;
                if (data->pMessage != nullptr) m.text = data->pMessage;
            }
            static_cast<Impl*>(user)->receive(std::move(m));
        } catch (...) {
        }
        return VK_FALSE;  // never abort the call that triggered the message
    }
};

namespace {

Result<UniqueInstance> createInstance(bool validation, bool syncValidation,
                                      const VkDebugUtilsMessengerCreateInfoEXT* messengerInfo) {
    if (auto s = loadVulkan(); !s) return s.error();
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "vqm";
    app.applicationVersion = VK_MAKE_API_VERSION(0, 0, 1, 0);
    app.pEngineName = "vqm";
    app.apiVersion = kApiVersion;

    std::vector<const char*> layers;
    std::vector<const char*> extensions;
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    const VkValidationFeatureEnableEXT syncFeature =
        VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
    const void* next = nullptr;
    if (validation) {
        if (!layerAvailable(kValidationLayer))
            return makeError(Errc::unsupported,
                             std::string("validation was asked for but ") + kValidationLayer +
                                 " is not installed (Debian: vulkan-validationlayers)");
        layers.push_back(kValidationLayer);
        if (!instanceExtensionAvailable(nullptr, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) &&
            !instanceExtensionAvailable(kValidationLayer, VK_EXT_DEBUG_UTILS_EXTENSION_NAME))
            return makeError(Errc::unsupported,
                             "validation was asked for but VK_EXT_debug_utils is not available");
        extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        next = messengerInfo;  // messages from vkCreateInstance and vkDestroyInstance too
        if (syncValidation) {
            if (!instanceExtensionAvailable(kValidationLayer,
                                            VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME))
                return makeError(
                    Errc::unsupported,
                    "synchronization validation was asked for but the validation layer lacks "
                    "VK_EXT_validation_features");
            extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
            features.enabledValidationFeatureCount = 1;
            features.pEnabledValidationFeatures = &syncFeature;
            features.pNext = next;
            next = &features;
        }
    }

    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.pNext = next;
    info.pApplicationInfo = &app;
    info.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
    info.ppEnabledLayerNames = layers.data();
    info.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    VkInstance instance = VK_NULL_HANDLE;
    const VkResult r = vkCreateInstance(&info, nullptr, &instance);
    // No driver at all (no ICD manifest, or the loader found nothing it can load).
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED) {
        Error e = makeError(Errc::no_vulkan, std::string(kNoDevice) +
                                                 " (vkCreateInstance: " + vkResultName(r) + ")");
        e.vkResult = static_cast<std::int32_t>(r);
        return e;
    }
    if (auto s = check(r, "vkCreateInstance"); !s) return s.error();
    loadVulkanInstance(instance);
    return UniqueInstance(instance);
}

}  // namespace

Result<std::vector<DeviceInfo>> Context::enumerateDevices() {
    auto instance = createInstance(false, false, nullptr);
    if (!instance) return instance.error();
    auto pds = physicalDevices(instance->get());
    if (!pds) return pds.error();
    std::vector<DeviceInfo> out;
    for (std::uint32_t i = 0; i < pds->size(); ++i) out.push_back(describeDevice((*pds)[i], i));
    return out;
}

namespace {

// The steps of Context::create, in order, each on the Impl it fills.
struct ContextSteps {
    static Status createMessenger(Context::Impl& self,
                                  const VkDebugUtilsMessengerCreateInfoEXT& messengerInfo) {
        VkInstance inst = self.instanceHandle;
        auto createFn = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(inst, "vkCreateDebugUtilsMessengerEXT"));
        auto destroyFn = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(inst, "vkDestroyDebugUtilsMessengerEXT"));
        if (createFn == nullptr || destroyFn == nullptr)
            return makeError(Errc::device,
                             "vkGetInstanceProcAddr found no VK_EXT_debug_utils functions");
        VkDebugUtilsMessengerEXT m = VK_NULL_HANDLE;
        if (auto s = check(createFn(inst, &messengerInfo, nullptr, &m),
                           "vkCreateDebugUtilsMessengerEXT");
            !s)
            return s;
        self.messenger = Messenger(inst, m, destroyFn);
        return {};
    }

    // Describes every device, picks one (selectDevice()) and opens it with one compute queue.
    static Status openDevice(Context::Impl& self) {
        auto pds = physicalDevices(self.instanceHandle);
        if (!pds) return pds.error();
        for (std::uint32_t i = 0; i < pds->size(); ++i)
            self.devices.push_back(describeDevice((*pds)[i], i));
        auto chosen = selectDevice(self.options.device, self.devices);
        if (!chosen) return chosen.error();
        self.chosen = *chosen;
        self.physical = (*pds)[*chosen];
        vkGetPhysicalDeviceProperties(self.physical, &self.properties);
        vkGetPhysicalDeviceMemoryProperties(self.physical, &self.memory);
        self.family = pickQueueFamily(self.physical, &self.timestampBits);

        const float priority = 1.0f;
        VkDeviceQueueCreateInfo queueInfo{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
        queueInfo.queueFamilyIndex = self.family;
        queueInfo.queueCount = 1;
        queueInfo.pQueuePriorities = &priority;
        VkDeviceCreateInfo deviceInfo{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
        deviceInfo.queueCreateInfoCount = 1;
        deviceInfo.pQueueCreateInfos = &queueInfo;
        VkDevice device = VK_NULL_HANDLE;
        if (auto s = check(vkCreateDevice(self.physical, &deviceInfo, nullptr, &device),
                           "vkCreateDevice");
            !s)
            return s;
        self.device = UniqueDevice(device);
        self.deviceHandle = device;
        vkGetDeviceQueue(device, self.family, 0, &self.queue);
        return {};
    }

    // The limits the jobs work within: the device's, lowered by the options' test knobs.
    static Status setLimits(Context::Impl& self) {
        const ContextOptions& options = self.options;
        const VkPhysicalDeviceLimits& lim = self.properties.limits;
        const std::uint32_t wgLimit =
            std::min(lim.maxComputeWorkGroupInvocations, lim.maxComputeWorkGroupSize[0]);
        if (options.workgroupSize > wgLimit)
            return makeError(Errc::invalid_argument,
                             "workgroup size " + std::to_string(options.workgroupSize) +
                                 " exceeds the device's limit of " + std::to_string(wgLimit));
        self.workgroupSize =
            options.workgroupSize != 0 ? options.workgroupSize : std::min(256u, wgLimit);
        self.maxBindingBytes = lim.maxStorageBufferRange;
        if (options.maxBindingBytes != 0)
            self.maxBindingBytes = std::min(self.maxBindingBytes, options.maxBindingBytes);
        self.maxGroups = lim.maxComputeWorkGroupCount[0];
        if (options.maxGroupsPerDispatch != 0)
            self.maxGroups = std::min(self.maxGroups, options.maxGroupsPerDispatch);
        self.direct = self.devices[self.chosen].unifiedMemory && !options.forceStaging;
        return {};
    }

    // The pipeline cache: seeded from disk when the file is ours and this device's.
    static Status createPipelineCache(Context::Impl& self) {
        const DeviceInfo& info = self.devices[self.chosen];
        std::vector<std::uint8_t> seed;
        if (self.options.pipelineCache) {
            const auto dir = detail::pipelineCacheDirectory(self.options.pipelineCacheDir);
            if (!dir.empty()) {
                self.cacheFile = detail::pipelineCacheFile(dir, info);
                seed = detail::loadPipelineCache(self.cacheFile, info, self.cacheStatus);
            }
        }
        const VkDevice device = self.deviceHandle;
        VkPipelineCacheCreateInfo cacheInfo{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
        cacheInfo.initialDataSize = seed.size();
        cacheInfo.pInitialData = seed.empty() ? nullptr : seed.data();
        VkPipelineCache cache = VK_NULL_HANDLE;
        VkResult r = vkCreatePipelineCache(device, &cacheInfo, nullptr, &cache);
        if (r < 0 && !seed.empty()) {
            // The driver refused data that passed our checks: start empty rather than fail.
            self.cacheStatus =
                std::string("ignored: the driver refused it (") + vkResultName(r) + ")";
            cacheInfo.initialDataSize = 0;
            cacheInfo.pInitialData = nullptr;
            r = vkCreatePipelineCache(device, &cacheInfo, nullptr, &cache);
        }
        if (auto s = check(r, "vkCreatePipelineCache"); !s) return s;
        self.cache = UniquePipelineCache(device, cache);
        self.cacheHandle = cache;
        return {};
    }
};

VkDebugUtilsMessengerCreateInfoEXT messengerInfoFor(Context::Impl* self) {
    VkDebugUtilsMessengerCreateInfoEXT info{
        VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = &Context::Impl::callback;
    info.pUserData = self;
    return info;
}

}  // namespace

Result<Context> Context::create(const ContextOptions& options) {
    auto impl = std::make_unique<Impl>();
    impl->options = options;
    const VkDebugUtilsMessengerCreateInfoEXT messengerInfo = messengerInfoFor(impl.get());
    auto instance =
        createInstance(options.validation, options.synchronizationValidation, &messengerInfo);
    if (!instance) return instance.error();
    impl->instance = std::move(*instance);
    impl->instanceHandle = impl->instance.get();
    if (options.validation)
        if (auto s = ContextSteps::createMessenger(*impl, messengerInfo); !s) return s.error();
    if (auto s = ContextSteps::openDevice(*impl); !s) return s.error();
    if (auto s = ContextSteps::setLimits(*impl); !s) return s.error();
    if (auto s = ContextSteps::createPipelineCache(*impl); !s) return s.error();
    return Context(std::move(impl));
}

namespace {

// What adoption requires of the caller's handles: the name of every null one.
std::vector<std::string> nullHandles(const AdoptedDevice& d) {
    std::vector<std::string> out;
    if (d.instance == VK_NULL_HANDLE) out.push_back("instance is VK_NULL_HANDLE");
    if (d.physicalDevice == VK_NULL_HANDLE) out.push_back("physicalDevice is VK_NULL_HANDLE");
    if (d.device == VK_NULL_HANDLE) out.push_back("device is VK_NULL_HANDLE");
    if (d.getInstanceProcAddr == nullptr) out.push_back("getInstanceProcAddr is null");
    return out;
}

// Why the caller's device cannot run vqm's kernels, one reason per failed requirement.
std::vector<std::string> adoptionRefusals(const AdoptedDevice& d, const DeviceInfo& info,
                                          const VkPhysicalDeviceLimits& lim) {
    std::vector<std::string> out;
    if (d.instanceApiVersion < kApiVersion)
        out.push_back("the instance's API version " + versionString(d.instanceApiVersion) +
                      " is below the 1.1 that vqm needs");
    if (info.apiVersion < kApiVersion)
        out.push_back("the device's Vulkan " + versionString(info.apiVersion) +
                      " is below the 1.1 that vqm needs");
    const std::vector<VkQueueFamilyProperties> families = queueFamilies(d.physicalDevice);
    const std::size_t n = families.size();
    if (d.queueFamily >= n)
        out.push_back("queue family " + std::to_string(d.queueFamily) +
                      " does not exist (the device has " + std::to_string(n) + ")");
    else if ((families[d.queueFamily].queueFlags & VK_QUEUE_COMPUTE_BIT) == 0)
        out.push_back("queue family " + std::to_string(d.queueFamily) + " has no compute support");
    if (std::min(lim.maxComputeWorkGroupInvocations, lim.maxComputeWorkGroupSize[0]) < 64)
        out.push_back("compute workgroups below 64 invocations");
    if (lim.maxStorageBufferRange < (1u << 16)) out.push_back("storage buffer range below 64 KiB");
    if (lim.maxPushConstantsSize < 128) out.push_back("push constants below 128 bytes");
    return out;
}

// The caller's physical device described, at its index in its instance's enumeration.
Status describeAdopted(Context::Impl& self, VkPhysicalDevice physical) {
    auto pds = physicalDevices(self.instanceHandle);
    if (!pds) return pds.error();
    self.chosen = UINT32_MAX;
    for (std::uint32_t i = 0; i < pds->size(); ++i) {
        self.devices.push_back(describeDevice((*pds)[i], i));
        if ((*pds)[i] == physical) self.chosen = i;
    }
    if (self.chosen == UINT32_MAX)
        return makeError(Errc::invalid_argument,
                         "the adopted physical device is not one of the instance's");
    return {};
}

}  // namespace

Result<Context> Context::adopt(const AdoptedDevice& device, const ContextOptions& options) {
    if (auto nulls = nullHandles(device); !nulls.empty()) {
        Error e = makeError(Errc::invalid_argument,
                            "cannot adopt the caller's Vulkan objects: " + nulls.front());
        e.refusals = std::move(nulls);
        return e;
    }
    if (auto s = adoptVulkan(device.getInstanceProcAddr, device.instance); !s) return s.error();
    auto impl = std::make_unique<Impl>();
    impl->options = options;
    impl->adopted = true;
    impl->instanceHandle = device.instance;
    impl->deviceHandle = device.device;
    impl->physical = device.physicalDevice;
    if (auto s = describeAdopted(*impl, device.physicalDevice); !s) return s.error();
    vkGetPhysicalDeviceProperties(impl->physical, &impl->properties);
    vkGetPhysicalDeviceMemoryProperties(impl->physical, &impl->memory);
    auto refusals = adoptionRefusals(device, impl->devices[impl->chosen], impl->properties.limits);
    if (!refusals.empty()) {
        std::string message = "the adopted device cannot run vqm:";
        for (const auto& r : refusals) message += " " + r + ";";
        message.pop_back();
        Error e = makeError(Errc::no_suitable_device, std::move(message));
        e.refusals = std::move(refusals);
        return e;
    }
    impl->family = device.queueFamily;
    impl->timestampBits = queueFamilies(impl->physical)[impl->family].timestampValidBits;
    impl->queue = device.queue;
    impl->cacheHandle = device.pipelineCache;
    if (auto s = ContextSteps::setLimits(*impl); !s) return s.error();
    return Context(std::move(impl));
}

Context::Context(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Context::Context(Context&&) noexcept = default;
Context& Context::operator=(Context&&) noexcept = default;
Context::~Context() = default;

const ContextOptions& Context::options() const {
    return impl_->options;
}
const DeviceInfo& Context::deviceInfo() const {
    return impl_->devices[impl_->chosen];
}
const std::vector<DeviceInfo>& Context::devices() const {
    return impl_->devices;
}
VkInstance Context::instance() const {
    return impl_->instanceHandle;
}
VkPhysicalDevice Context::physicalDevice() const {
    return impl_->physical;
}
VkDevice Context::device() const {
    return impl_->deviceHandle;
}
bool Context::adopted() const {
    return impl_->adopted;
}
VkQueue Context::queue() const {
    return impl_->queue;
}
std::uint32_t Context::queueFamily() const {
    return impl_->family;
}
std::uint32_t Context::timestampValidBits() const {
    return impl_->timestampBits;
}
VkPipelineCache Context::pipelineCache() const {
    return impl_->cacheHandle;
}
const VkPhysicalDeviceLimits& Context::limits() const {
    return impl_->properties.limits;
}
const VkPhysicalDeviceMemoryProperties& Context::memoryProperties() const {
    return impl_->memory;
}
bool Context::directMemory() const {
    return impl_->direct;
}
std::uint32_t Context::workgroupSize() const {
    return impl_->workgroupSize;
}
std::uint64_t Context::maxBindingBytes() const {
    return impl_->maxBindingBytes;
}
std::uint32_t Context::maxGroupsPerDispatch() const {
    return impl_->maxGroups;
}

std::vector<ValidationMessage> Context::validationMessages() const {
    std::lock_guard lock(impl_->messagesMutex);
    return impl_->messages;
}
std::size_t Context::validationMessageCount() const {
    std::lock_guard lock(impl_->messagesMutex);
    return impl_->messages.size();
}
void Context::clearValidationMessages() {
    std::lock_guard lock(impl_->messagesMutex);
    impl_->messages.clear();
}

const std::filesystem::path& Context::pipelineCacheFile() const {
    return impl_->cacheFile;
}
const std::string& Context::pipelineCacheLoadStatus() const {
    return impl_->cacheStatus;
}
Status Context::savePipelineCache() const {
    return impl_->save();
}

const RunStats& Context::lastRunStats() const {
    return impl_->last;
}
void Context::setLastRunStats(const RunStats& stats) {
    impl_->last = stats;
}

Context::JobState* Context::findJobState(std::type_index type) const {
    for (const auto& [t, s] : impl_->states)
        if (t == type) return s.get();
    return nullptr;
}
void Context::addJobState(std::type_index type, std::unique_ptr<JobState> state) {
    impl_->states.emplace_back(type, std::move(state));
}

}  // namespace vqm::gpu
