// The Vulkan context: instance (optionally with the Khronos validation layer and a debug
// messenger), the device the caller picked or the best one, a compute queue, a pipeline cache
// persisted on disk, and the long-lived per-job state (pipelines, reusable buffers) of the GPU
// jobs. Jobs describe one batch; everything that outlives a batch lives here (docs/STYLE.md,
// "Contexts").
//
// A Context is used by one thread at a time; two threads need two contexts. It is movable; every
// object it hands out (buffers, pipelines, job state) must be destroyed before it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <typeindex>
#include <vector>

#include "vqm/gpu/vk.hpp"
#include "vqm/result.hpp"

namespace vqm::gpu {

enum class DeviceType { other, integrated, discrete, virtual_gpu, cpu };
// "discrete", "integrated", "virtual", "cpu", "other".
const char* deviceTypeName(DeviceType type) noexcept;

struct MemoryHeapInfo {
    std::uint64_t bytes = 0;
    bool deviceLocal = false;
};

// What vqm knows about one physical device: enough to choose one and to explain the choice.
struct DeviceInfo {
    std::uint32_t index = 0;  // position in vkEnumeratePhysicalDevices, the `index` to select
    std::string name;
    DeviceType type = DeviceType::other;
    std::string driverName;  // VkPhysicalDeviceDriverProperties, empty when the driver lacks it
    std::string driverInfo;
    std::uint32_t apiVersion = 0;  // VK_MAKE_API_VERSION form
    std::uint32_t vendorID = 0;
    std::uint32_t deviceID = 0;
    std::uint8_t pipelineCacheUUID[VK_UUID_SIZE] = {};
    std::vector<MemoryHeapInfo> heaps;
    std::uint64_t maxStorageBufferRange = 0;
    std::uint32_t maxComputeWorkGroupCountX = 0;
    std::uint32_t maxComputeWorkGroupInvocations = 0;
    std::uint32_t maxComputeWorkGroupSizeX = 0;
    float timestampPeriod = 0.0f;  // nanoseconds per timestamp tick
    bool shaderFloat64 = false;
    // Some memory type is device-local and host-visible and the device is integrated or a CPU:
    // the host can write inputs into, and read results from, the memory the shader uses.
    bool unifiedMemory = false;
    // Why this device cannot run vqm (no compute queue, Vulkan < 1.1); empty when it can.
    std::string refusal;

    // "[0] llvmpipe (LLVM 15.0.6, 256 bits), cpu, Vulkan 1.3.230, llvmpipe Mesa 22.3.6 ..."
    std::string describe() const;
};

// Which device a Context opens.
struct DeviceSelector {
    enum class By { best, index, name, type };
    By by = By::best;
    std::uint32_t index = 0;                 // By::index
    std::string name;                        // By::name: a case-insensitive substring
    DeviceType type = DeviceType::discrete;  // By::type

    // discrete > integrated > virtual > cpu > other among the usable devices.
    static DeviceSelector best() { return {}; }
    static DeviceSelector byIndex(std::uint32_t i) {
        return {By::index, i, {}, DeviceType::discrete};
    }
    static DeviceSelector byName(std::string s) {
        return {By::name, 0, std::move(s), DeviceType::discrete};
    }
    static DeviceSelector byType(DeviceType t) { return {By::type, 0, {}, t}; }
};

// The index of the device `selector` picks among `devices` (as Context::create picks it): the
// best usable match, a refused device never. Fails with Errc::no_suitable_device when none fits
// (an index past the end, a refused device asked by index, or no usable match); the message is
// one line listing the devices, and Error::refusals holds "[index] name: reason" for every
// refused device.
Result<std::uint32_t> selectDevice(const DeviceSelector& selector,
                                   const std::vector<DeviceInfo>& devices);

struct ValidationMessage {
    enum class Severity { verbose, info, warning, error };
    Severity severity = Severity::error;
    std::string id;    // VUID or message id name, may be empty
    std::string text;  // the full message
};

struct ContextOptions {
    DeviceSelector device = DeviceSelector::best();

    // Enable VK_LAYER_KHRONOS_validation and a VK_EXT_debug_utils messenger (warnings and errors).
    // Context::create fails with Errc::unsupported when the layer is not installed.
    bool validation = false;
    // With validation: also the layer's synchronization validation (hazards between commands).
    bool synchronizationValidation = false;
    // Called for every message, possibly from a driver thread, in addition to the context's own
    // list (Context::validationMessages()). Must not throw; exceptions are swallowed.
    std::function<void(const ValidationMessage&)> onValidationMessage;

    // Stage through host-visible buffers and copies even where the device memory is host-visible
    // (lavapipe, integrated GPUs), so that tests exercise the discrete-GPU path anywhere.
    bool forceStaging = false;

    // Persist the pipeline cache in `pipelineCacheDir` (empty: $XDG_CACHE_HOME/vqm, else
    // ~/.cache/vqm; no cache when neither exists). A corrupt or foreign file is ignored.
    bool pipelineCache = true;
    std::filesystem::path pipelineCacheDir;

    // Streaming: the target size of one chunk buffer. Inputs larger than a chunk are processed in
    // a ring of chunk buffers, so device memory stays bounded whatever the input size.
    std::size_t chunkBytes = std::size_t(32) << 20;
    // Workgroup size of vqm's kernels; 0 picks min(256, the device's limits).
    std::uint32_t workgroupSize = 0;
    // For tests: lower the device's binding size and dispatch size limits (0 keeps the device's)
    // to exercise the chunking on small inputs.
    std::uint64_t maxBindingBytes = 0;
    std::uint32_t maxGroupsPerDispatch = 0;
    // Longest wait for one submission before a run fails with Errc::device.
    std::uint64_t fenceTimeoutNs = 120'000'000'000ull;
};

// The caller's Vulkan objects that Context::adopt() works with. vqm never destroys them; they
// must outlive the context and everything it handed out.
struct AdoptedDevice {
    VkInstance instance = VK_NULL_HANDLE;
    // VkApplicationInfo::apiVersion the instance was created with: at least Vulkan 1.1, since
    // vqm calls 1.1 entry points (vkGetPhysicalDeviceProperties2) through it.
    std::uint32_t instanceApiVersion = 0;
    VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    // A family of `device` with compute support (and so transfer), created with a queue.
    std::uint32_t queueFamily = UINT32_MAX;
    // A queue of that family, used only by the blocking helpers (gpu::run and the like, which
    // submit and wait); VK_NULL_HANDLE for a context that only records into the caller's command
    // buffers (the blocking helpers then fail with Errc::invalid_argument). The caller
    // synchronises its own use of the queue with vqm's, as Vulkan requires.
    VkQueue queue = VK_NULL_HANDLE;
    // Optional: the caller's pipeline cache, used for vqm's pipelines (never saved by vqm).
    VkPipelineCache pipelineCache = VK_NULL_HANDLE;
    // The function the caller loaded Vulkan with (the loader's vkGetInstanceProcAddr).
    PFN_vkGetInstanceProcAddr getInstanceProcAddr = nullptr;
};

// What the last job run on a context did, for benchmarks and tests.
struct RunStats {
    bool timed = false;          // the queue supports timestamps and the run dispatched work
    double kernelSeconds = 0.0;  // GPU time of the dispatches, summed over chunks (timestamps)
    double wallSeconds = 0.0;    // host time of run(), staging and copies included
    std::size_t chunks = 0;
    std::size_t dispatches = 0;
    std::size_t submissions = 0;
    bool staged = false;  // copies through staging buffers (discrete path) rather than direct
};

class Context {
  public:
    // Base class of the long-lived state a GPU job keeps in a context (see jobState()).
    class JobState {
      public:
        JobState() = default;
        JobState(const JobState&) = delete;
        JobState& operator=(const JobState&) = delete;
        virtual ~JobState() = default;
    };

    // Creates the instance, selects a device (selectDevice()) and opens it. Fails with a message
    // that says why: Errc::no_vulkan for no loader or driver ("no Vulkan device found: is
    // mesa-vulkan-drivers (lavapipe) installed?"), Errc::no_suitable_device for a selection that
    // matches nothing (the message lists every device, Error::refusals why each refused one was),
    // errcOf() of a failing Vulkan call's VkResult (kept in Error::vkResult), Errc::unsupported
    // when validation is asked and the layer is missing.
    static Result<Context> create(const ContextOptions& options = {});

    // A context over the caller's instance and device (AdoptedDevice): vqm creates its own
    // pipelines, buffers and descriptor sets on `device.device` and destroys only those. The
    // options' device selector, validation, synchronizationValidation, onValidationMessage and
    // pipeline cache settings do not apply (validation is the caller's instance's); the others
    // (chunk size, workgroup size, test limits, forceStaging, fenceTimeoutNs) do.
    //
    // Fails with Errc::invalid_argument when a required handle is null (every null one named in
    // Error::refusals), Errc::no_suitable_device when the device cannot run vqm's kernels, with
    // one reason per failed requirement in Error::refusals and the message: the instance's or the
    // device's API version below 1.1, a queue family that does not exist or lacks compute, or a
    // limit below what the kernels need (workgroup invocations, storage buffer range, push
    // constants); Errc::unsupported when vqm already loaded Vulkan through another
    // vkGetInstanceProcAddr than the caller's (vqm calls through one loader per process).
    //
    // Destroying an adopted context waits for vqm's own submissions only: the caller makes sure
    // that none of its command buffers that recorded vqm work is still pending.
    static Result<Context> adopt(const AdoptedDevice& device, const ContextOptions& options = {});

    // True for a context made by adopt().
    bool adopted() const;

    // Lists every physical device with the reason it would be refused (a temporary instance).
    static Result<std::vector<DeviceInfo>> enumerateDevices();

    Context(Context&&) noexcept;
    Context& operator=(Context&&) noexcept;
    ~Context();  // saves the pipeline cache (errors ignored; call savePipelineCache() to see them)

    const ContextOptions& options() const;
    const DeviceInfo& deviceInfo() const;            // the selected device
    const std::vector<DeviceInfo>& devices() const;  // all devices, with refusals

    VkInstance instance() const;
    VkPhysicalDevice physicalDevice() const;
    VkDevice device() const;
    VkQueue queue() const;  // a queue with compute (and so transfer) support
    std::uint32_t queueFamily() const;
    std::uint32_t timestampValidBits() const;  // 0: the queue cannot write timestamps
    VkPipelineCache pipelineCache() const;
    const VkPhysicalDeviceLimits& limits() const;
    const VkPhysicalDeviceMemoryProperties& memoryProperties() const;

    // True when jobs write inputs straight into mapped device memory (unified memory and not
    // forceStaging); false when they stage through host-visible buffers and copies.
    bool directMemory() const;
    // The limits the jobs work within: the device's, lowered by the options' test knobs.
    std::uint32_t workgroupSize() const;
    std::uint64_t maxBindingBytes() const;
    std::uint32_t maxGroupsPerDispatch() const;

    // Validation messages received so far (warnings and errors), oldest first.
    std::vector<ValidationMessage> validationMessages() const;
    std::size_t validationMessageCount() const;
    void clearValidationMessages();

    // The pipeline cache file ("" when disabled) and what happened when it was loaded:
    // "disabled", "absent", "loaded", or "ignored: <why>".
    const std::filesystem::path& pipelineCacheFile() const;
    const std::string& pipelineCacheLoadStatus() const;
    // Writes the cache (to a temporary file, then renamed over the old one).
    Status savePipelineCache() const;

    // The state job type T keeps in this context, created on first use with T::create(Context&)
    // (returning Result<std::unique_ptr<T>>); destroyed with the context, before the device.
    template <typename T>
    Result<T*> jobState() {
        if (JobState* s = findJobState(typeid(T))) return static_cast<T*>(s);
        auto created = T::create(*this);
        if (!created) return created.error();
        T* raw = created->get();
        addJobState(typeid(T), std::move(*created));
        return raw;
    }

    // What the last job run did (timings for benchmarks). Jobs write it on success.
    const RunStats& lastRunStats() const;
    void setLastRunStats(const RunStats& stats);

    struct Impl;

  private:
    explicit Context(std::unique_ptr<Impl> impl);
    JobState* findJobState(std::type_index type) const;
    void addJobState(std::type_index type, std::unique_ptr<JobState> state);

    std::unique_ptr<Impl> impl_;
};

}  // namespace vqm::gpu
