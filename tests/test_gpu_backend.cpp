// vqm as a renderer's back end: the test plays the engine. It opens its own instance and device
// with raw Vulkan calls (validation and synchronization validation on, its own messenger), hands
// them to Context::adopt, records vqm's jobs into its own command buffers between its own fills
// and copies, submits on its own queue, and checks the results against the CPU reference. Also:
// frames in flight with no creation in a steady frame, refusals of the caller's objects, and an
// adopted context beside one that vqm opened itself. Any validation message fails a test.
#include <dlfcn.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gpu/context.hpp"
#include "vqm/gpu/local_to_model.hpp"
#include "vqm/gpu/skinning.hpp"
#include "vqm/gpu/transform_points.hpp"
#include "vqm/jobs.hpp"
#include "vqm/std430.hpp"
#include "vqm_gpu_test_support.hpp"
#include "vqm_skinning_test_support.hpp"
#include "vqm_test_support.hpp"

namespace {

using namespace vqm;
using vqm::gpu::AdoptedDevice;
using vqm::gpu::Context;
using vqm::gpu::DevicePointBatch;
using vqm::gpu::TransformPointsRecorder;
using vqm::gpu::VQMStd430;
using vqm::test::gpu::FastRandom;
using vqm::test::gpu::pointTolerance;

// The engine's Vulkan: functions loaded by the test from the loader, not vqm's.
struct Fns {
#define VQM_TEST_FN(name) PFN_vk##name name = nullptr;
#define VQM_TEST_FNS(X)                                                                            \
    X(CreateInstance)                                                                              \
    X(DestroyInstance)                                                                             \
    X(EnumeratePhysicalDevices)                                                                    \
    X(GetPhysicalDeviceQueueFamilyProperties) X(GetPhysicalDeviceMemoryProperties) X(CreateDevice) \
        X(DestroyDevice) X(GetDeviceQueue) X(DeviceWaitIdle) X(CreateCommandPool)                  \
            X(DestroyCommandPool) X(AllocateCommandBuffers) X(BeginCommandBuffer)                  \
                X(EndCommandBuffer) X(CmdFillBuffer) X(CmdCopyBuffer) X(CmdPipelineBarrier)        \
                    X(QueueSubmit) X(QueueWaitIdle) X(CreateBuffer) X(DestroyBuffer)               \
                        X(GetBufferMemoryRequirements) X(AllocateMemory) X(FreeMemory)             \
                            X(BindBufferMemory) X(MapMemory) X(CreateDebugUtilsMessengerEXT)       \
                                X(DestroyDebugUtilsMessengerEXT)
    VQM_TEST_FNS(VQM_TEST_FN)
    PFN_vkGetInstanceProcAddr getInstanceProcAddr = nullptr;
};

VKAPI_ATTR VkBool32 VKAPI_CALL collect(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                       VkDebugUtilsMessageTypeFlagsEXT,
                                       const VkDebugUtilsMessengerCallbackDataEXT* data,
                                       void* user) {
    auto* log = static_cast<vqm::test::gpu::ValidationLog*>(user);
    std::lock_guard lock(log->mutex);
    log->messages.push_back(data != nullptr && data->pMessage != nullptr ? data->pMessage : "?");
    return VK_FALSE;
}

void require(VkResult r, const char* what) {
    if (r != VK_SUCCESS)
        throw std::runtime_error(std::string(what) + " failed: " + std::to_string(r));
}

// A host-visible, coherent buffer of the engine's, mapped.
struct EngineBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    float* data = nullptr;
    VkDeviceSize bytes = 0;
};

// The engine: instance (validation, synchronization validation, a messenger into `log`), the
// first device with a compute queue family, one queue, a command pool and buffers. Destroyed in
// its destructor, after vqm's objects.
class Engine {
  public:
    explicit Engine(std::uint32_t apiVersion = VK_API_VERSION_1_1) {
        void* lib = dlopen("libvulkan.so.1", RTLD_NOW | RTLD_LOCAL);
        if (lib == nullptr) throw std::runtime_error("no libvulkan.so.1");
        f.getInstanceProcAddr =
            reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(lib, "vkGetInstanceProcAddr"));
        f.CreateInstance = reinterpret_cast<PFN_vkCreateInstance>(
            f.getInstanceProcAddr(VK_NULL_HANDLE, "vkCreateInstance"));
        createInstance(apiVersion);
#define VQM_TEST_LOAD(name) \
    f.name = reinterpret_cast<PFN_vk##name>(f.getInstanceProcAddr(instance, "vk" #name));
        VQM_TEST_FNS(VQM_TEST_LOAD)
        VkDebugUtilsMessengerCreateInfoEXT m = messengerInfo();
        require(f.CreateDebugUtilsMessengerEXT(instance, &m, nullptr, &messenger), "messenger");
        createDevice();
    }
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;
    ~Engine() {
        f.DeviceWaitIdle(device);
        for (auto& b : buffers) {
            f.DestroyBuffer(device, b->buffer, nullptr);
            f.FreeMemory(device, b->memory, nullptr);
        }
        f.DestroyCommandPool(device, pool, nullptr);
        f.DestroyDevice(device, nullptr);
        f.DestroyDebugUtilsMessengerEXT(instance, messenger, nullptr);
        f.DestroyInstance(instance, nullptr);
    }

    AdoptedDevice adopted() const {
        return {.instance = instance,
                .instanceApiVersion = VK_API_VERSION_1_1,
                .physicalDevice = physical,
                .device = device,
                .queueFamily = family,
                .queue = queue,
                .pipelineCache = VK_NULL_HANDLE,
                .getInstanceProcAddr = f.getInstanceProcAddr};
    }

    EngineBuffer& buffer(VkDeviceSize bytes) {
        auto b = std::make_unique<EngineBuffer>();
        b->bytes = bytes;
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = bytes;
        info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                     VK_BUFFER_USAGE_TRANSFER_DST_BIT;
        require(f.CreateBuffer(device, &info, nullptr, &b->buffer), "vkCreateBuffer");
        VkMemoryRequirements req{};
        f.GetBufferMemoryRequirements(device, b->buffer, &req);
        VkPhysicalDeviceMemoryProperties mem{};
        f.GetPhysicalDeviceMemoryProperties(physical, &mem);
        const VkMemoryPropertyFlags want =
            VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = UINT32_MAX;
        for (std::uint32_t i = 0; i < mem.memoryTypeCount && alloc.memoryTypeIndex == UINT32_MAX;
             ++i)
            if ((req.memoryTypeBits & (1u << i)) &&
                (mem.memoryTypes[i].propertyFlags & want) == want)
                alloc.memoryTypeIndex = i;
        require(f.AllocateMemory(device, &alloc, nullptr, &b->memory), "vkAllocateMemory");
        require(f.BindBufferMemory(device, b->buffer, b->memory, 0), "vkBindBufferMemory");
        void* p = nullptr;
        require(f.MapMemory(device, b->memory, 0, VK_WHOLE_SIZE, 0, &p), "vkMapMemory");
        b->data = static_cast<float*>(p);
        buffers.push_back(std::move(b));
        return *buffers.back();
    }

    VkCommandBuffer begin() {
        VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        alloc.commandPool = pool;
        alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
        alloc.commandBufferCount = 1;
        VkCommandBuffer cb = VK_NULL_HANDLE;
        require(f.AllocateCommandBuffers(device, &alloc, &cb), "vkAllocateCommandBuffers");
        VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        require(f.BeginCommandBuffer(cb, &info), "vkBeginCommandBuffer");
        return cb;
    }
    void barrier(VkCommandBuffer cb, VkPipelineStageFlags src, VkAccessFlags srcAccess,
                 VkPipelineStageFlags dst, VkAccessFlags dstAccess) {
        VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        b.srcAccessMask = srcAccess;
        b.dstAccessMask = dstAccess;
        f.CmdPipelineBarrier(cb, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
    }
    // Ends every command buffer, submits them in order on the engine's queue, waits.
    void submitAndWait(const std::vector<VkCommandBuffer>& cbs) {
        for (VkCommandBuffer cb : cbs) require(f.EndCommandBuffer(cb), "vkEndCommandBuffer");
        VkSubmitInfo info{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        info.commandBufferCount = static_cast<std::uint32_t>(cbs.size());
        info.pCommandBuffers = cbs.data();
        require(f.QueueSubmit(queue, 1, &info, VK_NULL_HANDLE), "vkQueueSubmit");
        require(f.QueueWaitIdle(queue), "vkQueueWaitIdle");
    }
    // The engine's own work after vqm is gone: fill a buffer and copy it; true when it arrived.
    bool stillWorks() {
        EngineBuffer& a = buffer(256);
        EngineBuffer& b = buffer(256);
        VkCommandBuffer cb = begin();
        f.CmdFillBuffer(cb, a.buffer, 0, 256, 0x2a2a2a2au);
        barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
        const VkBufferCopy region{0, 0, 256};
        f.CmdCopyBuffer(cb, a.buffer, b.buffer, 1, &region);
        barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        submitAndWait({cb});
        std::uint32_t word = 0;
        std::memcpy(&word, reinterpret_cast<const char*>(b.data) + 252, 4);
        return word == 0x2a2a2a2au;
    }

    Fns f;
    VkInstance instance{};
    VkDebugUtilsMessengerEXT messenger{};
    VkPhysicalDevice physical{};
    VkDevice device{};
    std::uint32_t family{};
    VkQueue queue{};
    VkCommandPool pool{};
    std::vector<std::unique_ptr<EngineBuffer>> buffers;
    std::shared_ptr<vqm::test::gpu::ValidationLog> log =
        std::make_shared<vqm::test::gpu::ValidationLog>();

  private:
    VkDebugUtilsMessengerCreateInfoEXT messengerInfo() {
        VkDebugUtilsMessengerCreateInfoEXT m{
            VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
        m.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
        m.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                        VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                        VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
        m.pfnUserCallback = &collect;
        m.pUserData = log.get();
        return m;
    }

    void createInstance(std::uint32_t apiVersion) {
        VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
        app.apiVersion = apiVersion;
        const char* layer = "VK_LAYER_KHRONOS_validation";
        const char* extensions[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME,
                                    VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME};
        const VkValidationFeatureEnableEXT sync =
            VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
        VkDebugUtilsMessengerCreateInfoEXT m = messengerInfo();
        VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
        features.pNext = &m;
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = &sync;
        VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
        info.pNext = &features;
        info.pApplicationInfo = &app;
        info.enabledLayerCount = 1;
        info.ppEnabledLayerNames = &layer;
        info.enabledExtensionCount = 2;
        info.ppEnabledExtensionNames = extensions;
        require(f.CreateInstance(&info, nullptr, &instance), "vkCreateInstance");
    }

    void createDevice() {
        std::uint32_t n = 0;
        f.EnumeratePhysicalDevices(instance, &n, nullptr);
        std::vector<VkPhysicalDevice> pds(n);
        f.EnumeratePhysicalDevices(instance, &n, pds.data());
        for (VkPhysicalDevice pd : pds) {
            std::uint32_t k = 0;
            f.GetPhysicalDeviceQueueFamilyProperties(pd, &k, nullptr);
            std::vector<VkQueueFamilyProperties> fams(k);
            f.GetPhysicalDeviceQueueFamilyProperties(pd, &k, fams.data());
            for (std::uint32_t i = 0; i < k && physical == VK_NULL_HANDLE; ++i)
                if (fams[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
                    physical = pd;
                    family = i;
                }
        }
        if (physical == VK_NULL_HANDLE) throw std::runtime_error("no device with compute");
        const float priority = 1.0f;
        VkDeviceQueueCreateInfo q{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
        q.queueFamilyIndex = family;
        q.queueCount = 1;
        q.pQueuePriorities = &priority;
        VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
        info.queueCreateInfoCount = 1;
        info.pQueueCreateInfos = &q;
        require(f.CreateDevice(physical, &info, nullptr, &device), "vkCreateDevice");
        f.GetDeviceQueue(device, family, 0, &queue);
        VkCommandPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        poolInfo.queueFamilyIndex = family;
        require(f.CreateCommandPool(device, &poolInfo, nullptr, &pool), "vkCreateCommandPool");
    }
};

// The test's frame: an engine, every validation message a failure at the end.
class GpuBackend : public ::testing::Test {
  protected:
    void TearDown() override {
        engine.reset();
        for (const auto& m : log->take()) ADD_FAILURE() << "validation message: " << m;
    }
    Context adopt(const gpu::ContextOptions& options = {}) {
        auto c = Context::adopt(engine->adopted(), options);
        if (!c) throw std::runtime_error("adopt failed: " + c.error().message);
        return std::move(*c);
    }

    std::unique_ptr<Engine> engine = std::make_unique<Engine>();
    std::shared_ptr<vqm::test::gpu::ValidationLog> log = engine->log;
};

void fillRandom(EngineBuffer& b, std::size_t floats, std::uint64_t seed) {
    FastRandom rng(seed);
    for (std::size_t i = 0; i < floats; ++i) b.data[i] = rng.uniform(-100.0f, 100.0f);
}

// The CPU reference of `t` over `n` packed points of `in`.
std::vector<float> reference(const VQM& t, const float* in, std::size_t n) {
    std::vector<float> out(3 * n);
    TransformPointsJob<float> job;
    job.transform = t;
    job.input = {in, n, 3};
    job.output = {out.data(), n, 3};
    EXPECT_TRUE(job.run());
    return out;
}

void expectNear(const VQM& t, const float* in, const float* gpu, const std::vector<float>& cpu,
                std::size_t n) {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double tol = pointTolerance(t, {in[3 * i], in[3 * i + 1], in[3 * i + 2]});
        for (int k = 0; k < 3; ++k)
            if (!(std::abs(double(gpu[3 * i + k]) - double(cpu[3 * i + k])) <= tol)) ++bad;
    }
    EXPECT_EQ(bad, 0u) << "of " << n << " points";
}

TEST_F(GpuBackend, AdoptedContextRecordsBetweenTheCallersCommands) {
    constexpr std::size_t n = 1009, m = 257;  // n spans several chunks of a 4 KiB binding
    gpu::ContextOptions options;
    options.maxBindingBytes = 4096;
    options.pipelineCache = false;
    {
        Context ctx = adopt(options);
        EXPECT_TRUE(ctx.adopted());
        vqm::test::Random rng(1301);
        const VQM ta = rng.vqm(true).cast<float>(), tb = rng.vqm(true).cast<float>();
        EngineBuffer& src = engine->buffer(n * 12);
        EngineBuffer& dst = engine->buffer(n * 12);
        EngineBuffer& back = engine->buffer(n * 12);
        EngineBuffer& inPlace = engine->buffer(m * 12);
        fillRandom(src, 3 * n, 1);
        fillRandom(inPlace, 3 * m, 2);
        const std::vector<float> srcCopy(src.data, src.data + 3 * n);
        const std::vector<float> inPlaceCopy(inPlace.data, inPlace.data + 3 * m);

        auto recorder = TransformPointsRecorder::create(ctx, {});
        ASSERT_TRUE(recorder) << recorder.error().message;
        const std::vector<DevicePointBatch> batches{
            {ta, {src.buffer, 0, n * 12}, {dst.buffer, 0, n * 12}, n},
            {tb, {inPlace.buffer, 0, m * 12}, {inPlace.buffer, 0, m * 12}, m}};
        EXPECT_GT(recorder->dispatchesFor(batches), 3u);  // chunked
        VkCommandBuffer cb = engine->begin();
        // The engine's own commands before vqm's: clear the output...
        engine->f.CmdFillBuffer(cb, dst.buffer, 0, VK_WHOLE_SIZE, 0xffffffffu);
        engine->barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                        VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
        ASSERT_TRUE(recorder->record(cb, 0, batches));
        // ...and after: one barrier from the contract's stage and access, then a copy.
        engine->barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                        VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                        VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_HOST_READ_BIT);
        const VkBufferCopy region{0, 0, n * 12};
        engine->f.CmdCopyBuffer(cb, dst.buffer, back.buffer, 1, &region);
        engine->barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                        VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        engine->submitAndWait({cb});

        expectNear(ta, srcCopy.data(), back.data, reference(ta, srcCopy.data(), n), n);
        expectNear(tb, inPlaceCopy.data(), inPlace.data, reference(tb, inPlaceCopy.data(), m), m);
        EXPECT_EQ(std::memcmp(src.data, srcCopy.data(), n * 12), 0) << "the input changed";

        // The blocking helper on the adopted context (the engine's queue) gives the same bits.
        std::vector<float> blocking(3 * n);
        TransformPointsJob<float> job;
        job.transform = ta;
        job.input = {srcCopy.data(), n, 3};
        job.output = {blocking.data(), n, 3};
        gpu::TransformPointsOptions one;
        one.pointsPerInvocation = 1;
        ASSERT_TRUE(gpu::run(ctx, job, one));
        EXPECT_EQ(std::memcmp(blocking.data(), back.data, n * 12), 0);
    }
    // vqm's objects are gone; the engine's device is untouched and still works.
    EXPECT_TRUE(engine->stillWorks());
}

TEST_F(GpuBackend, FramesInFlightEachReadBackAndASteadyFrameCreatesNothing) {
    constexpr std::size_t n = 777, frames = 3;
    Context ctx = adopt();
    gpu::TransformPointsRecorderOptions ro;
    ro.ring.framesInFlight = frames;
    ro.ring.maxDispatchesPerFrame = 2;
    auto recorder = TransformPointsRecorder::create(ctx, ro);
    ASSERT_TRUE(recorder) << recorder.error().message;
    EngineBuffer& src = engine->buffer(n * 12);
    fillRandom(src, 3 * n, 3);
    std::vector<EngineBuffer*> out;
    std::vector<VQM> transforms;
    vqm::test::Random rng(77);
    for (std::size_t k = 0; k <= frames; ++k) {
        out.push_back(&engine->buffer(n * 12));
        // "time" k: a rotation about y by 0.3 k after a random shear, so every frame differs.
        transforms.push_back(VQMd(Vec3<double>(double(k), 0.0, 0.0),
                                  quatAxisAngle(Vec3<double>(0, 1, 0), 0.3 * double(k)).value(),
                                  rng.generalMatrix())
                                 .cast<float>());
    }
    const auto recordFrame = [&](std::size_t k) {
        VkCommandBuffer cb = engine->begin();
        const DevicePointBatch b{
            transforms[k], {src.buffer, 0, VK_WHOLE_SIZE}, {out[k]->buffer, 0, VK_WHOLE_SIZE}, n};
        EXPECT_TRUE(recorder->record(cb, k, {&b, 1}));
        engine->barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                        VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        return cb;
    };
    const std::uint64_t before = gpu::creationCount();
    std::vector<VkCommandBuffer> cbs;
    for (std::size_t k = 0; k < frames; ++k) cbs.push_back(recordFrame(k));  // back to back
    EXPECT_EQ(gpu::creationCount(), before) << "recording a frame created device objects";
    engine->submitAndWait(cbs);
    // Frame 3 reuses slot 0, now that frame 0 completed.
    engine->submitAndWait({recordFrame(frames)});
    EXPECT_EQ(gpu::creationCount(), before);
    for (std::size_t k = 0; k <= frames; ++k) {
        SCOPED_TRACE("frame " + std::to_string(k));
        expectNear(transforms[k], src.data, out[k]->data, reference(transforms[k], src.data, n), n);
    }
}

TEST_F(GpuBackend, RefusesTheCallersObjectsWithReasons) {
    AdoptedDevice d = engine->adopted();
    d.instanceApiVersion = VK_API_VERSION_1_0;
    d.queueFamily = 99;
    auto refused = Context::adopt(d);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, Errc::no_suitable_device);
    ASSERT_EQ(refused.error().refusals.size(), 2u) << refused.error().message;
    EXPECT_NE(refused.error().refusals[0].find("1.0.0 is below the 1.1"), std::string::npos);
    EXPECT_NE(refused.error().refusals[1].find("queue family 99 does not exist"),
              std::string::npos);

    d = engine->adopted();
    d.device = VK_NULL_HANDLE;
    d.getInstanceProcAddr = nullptr;
    auto nulls = Context::adopt(d);
    ASSERT_FALSE(nulls);
    EXPECT_EQ(nulls.error().code, Errc::invalid_argument);
    ASSERT_EQ(nulls.error().refusals.size(), 2u);
    EXPECT_EQ(nulls.error().refusals[0], "device is VK_NULL_HANDLE");

    d = engine->adopted();
    d.queue = VK_NULL_HANDLE;  // record only: the blocking helpers refuse
    auto ctx = Context::adopt(d);
    ASSERT_TRUE(ctx) << ctx.error().message;
    std::vector<float> pts(30, 1.0f);
    TransformPointsJob<float> job;
    job.input = {pts.data(), 10, 3};
    job.output = {pts.data(), 10, 3};
    auto blocking = gpu::run(*ctx, job);
    ASSERT_FALSE(blocking);
    EXPECT_EQ(blocking.error().code, Errc::invalid_argument);

    auto recorder = TransformPointsRecorder::create(*ctx, {});
    ASSERT_TRUE(recorder);
    EngineBuffer& b = engine->buffer(4096);
    const auto refuse = [&](VkCommandBuffer cb, DevicePointBatch batch, const char* what) {
        auto s = recorder->record(cb, 0, {&batch, 1});
        ASSERT_FALSE(s) << what;
        EXPECT_EQ(s.error().code, Errc::invalid_argument) << what;
    };
    VkCommandBuffer cb = engine->begin();
    refuse(VK_NULL_HANDLE, {VQM{}, {b.buffer, 0, 1200}, {b.buffer, 0, 1200}, 100}, "null cb");
    refuse(cb, {VQM{}, {b.buffer, 0, 1200}, {VK_NULL_HANDLE, 0, 1200}, 100}, "null buffer");
    refuse(cb, {VQM{}, {b.buffer, 0, 1200}, {b.buffer, 4, 1200}, 100}, "overlap");
    refuse(cb, {VQM{}, {b.buffer, 0, 1200}, {b.buffer, 2048, 1000}, 100}, "short range");
    const VkDeviceSize align = ctx->limits().minStorageBufferOffsetAlignment;
    if (align > 4)
        refuse(cb, {VQM{}, {b.buffer, 0, 12}, {b.buffer, 2048 + 4, 12}, 1}, "misaligned");
    gpu::TransformPointsRecorderOptions tiny;
    tiny.ring.maxDispatchesPerFrame = 1;
    gpu::ContextOptions small;
    small.maxBindingBytes = 1024;
    auto smallCtx = Context::adopt(engine->adopted(), small);
    ASSERT_TRUE(smallCtx);
    auto one = TransformPointsRecorder::create(*smallCtx, tiny);
    ASSERT_TRUE(one);
    const DevicePointBatch big{VQM{}, {b.buffer, 0, 3000}, {b.buffer, 0, 3000}, 250};
    auto s = one->record(cb, 0, {&big, 1});
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("dispatches"), std::string::npos) << s.error().message;
    engine->submitAndWait({cb});  // nothing was recorded by the refused calls
    EXPECT_TRUE(engine->stillWorks());
}

TEST_F(GpuBackend, AnAdoptedContextBesideOneVqmOpened) {
    auto ownLog = std::make_shared<vqm::test::gpu::ValidationLog>();
    auto created = Context::create(vqm::test::gpu::validatedOptions(ownLog));
    ASSERT_TRUE(created) << created.error().message;
    std::optional<Context> own(std::move(*created));
    Context adopted = adopt();
    vqm::test::Random rng(5);
    const VQM t = rng.vqm(true).cast<float>();
    std::vector<float> in(3 * 1000);
    FastRandom fr(9);
    for (float& x : in) x = fr.uniform(-10, 10);
    const std::vector<float> cpu = reference(t, in.data(), 1000);
    for (Context* ctx : {&*own, &adopted}) {
        std::vector<float> out(in.size());
        TransformPointsJob<float> job;
        job.transform = t;
        job.input = {in.data(), 1000, 3};
        job.output = {out.data(), 1000, 3};
        ASSERT_TRUE(gpu::run(*ctx, job));
        expectNear(t, in.data(), out.data(), cpu, 1000);
    }
    own.reset();  // vqm's own instance and device go first; the adopted context still works
    for (const auto& m : ownLog->take()) ADD_FAILURE() << "validation message: " << m;
    std::vector<float> again(in.size());
    TransformPointsJob<float> job;
    job.transform = t;
    job.input = {in.data(), 1000, 3};
    job.output = {again.data(), 1000, 3};
    ASSERT_TRUE(gpu::run(adopted, job));
    expectNear(t, in.data(), again.data(), cpu, 1000);
    EXPECT_TRUE(engine->stillWorks());
}

// The CPU reference of pose + skin: local to model space, the skin's joints gathered, skinned.
std::vector<glm::vec3> referencePoseAndSkin(const std::vector<std::int32_t>& parents,
                                            const std::vector<std::uint32_t>& jointNodes,
                                            const std::vector<VQM>& locals, std::size_t instances,
                                            const vqm::test::TestSkinMesh& mesh,
                                            const std::vector<Mat4<float>>& binds) {
    const std::size_t nodes = parents.size(), J = jointNodes.size();
    std::vector<VQM> models(locals.size());
    const LocalToModelJob<float> pose{parents, nullptr, instances, locals, models};
    EXPECT_TRUE(pose.run());
    std::vector<VQM> globals;
    for (std::size_t i = 0; i < instances; ++i)
        for (std::size_t j = 0; j < J; ++j) globals.push_back(models[i * nodes + jointNodes[j]]);
    std::vector<glm::vec3> positions(instances * mesh.vertexCount);
    SkinningJob<float> skin;
    skin.mesh = mesh.view();
    skin.mesh.normals = {};
    skin.mesh.tangents = {};
    skin.jointCount = J;
    skin.instances = instances;
    skin.positions = positions;
    skin.jointGlobals = globals;
    skin.inverseBindMatrices = binds;
    EXPECT_TRUE(skin.run());
    return positions;
}

// A random skeleton and skinned mesh on `ctx`, and per-frame locals: every frame its own pose.
struct PoseSkinScene {
    static constexpr std::size_t nodes = 24, J = 15, I = 9, V = 301;
    std::vector<std::int32_t> parents;
    std::vector<std::uint32_t> jointNodes;
    vqm::test::TestSkinMesh meshData;
    std::vector<Mat4<float>> binds;
    std::optional<gpu::SkinnedMesh> mesh;
    std::optional<gpu::SkinSkeleton> skeleton;
    std::vector<std::vector<VQM>> locals;

    PoseSkinScene(Context& ctx, std::size_t frames) {
        vqm::test::Random rng(2024);
        parents = vqm::test::randomForest(rng, int(nodes), 0.15);
        jointNodes.resize(nodes);
        std::iota(jointNodes.begin(), jointNodes.end(), 0u);
        jointNodes.resize(J);
        meshData = vqm::test::randomSkinMesh(rng, V, 4, J);
        for (std::size_t j = 0; j < J; ++j)
            binds.push_back(Mat4<float>(vqm::test::oracleMatrix(rng.vqm(j % 2 == 0))));
        auto m = gpu::SkinnedMesh::create(ctx, meshData.view(), binds);
        EXPECT_TRUE(m) << m.error().message;
        if (m) mesh.emplace(std::move(*m));
        auto k = gpu::SkinSkeleton::create(ctx, parents, jointNodes);
        EXPECT_TRUE(k) << k.error().message;
        if (k) skeleton.emplace(std::move(*k));
        locals.resize(frames);
        for (auto& frame : locals)
            for (std::size_t e = 0; e < nodes * I; ++e)
                frame.push_back(VQMd(rng.vec(-1, 1), rng.unitQuat(), rng.diagonalScale(0.8, 1.25))
                                    .cast<float>());
    }
    bool ready() const { return mesh && skeleton; }
};

// Pose + skin recorded for frames in flight into the engine's buffers: each frame equals the
// blocking poseAndSkinInto bit for bit (one implementation) and the CPU reference within a
// relative 1e-4; after the ring's first round, recording creates nothing. With `mapped` the
// locals are written into the ring's mapped slot (mapLocals) and recordMappedPoseAndSkin records
// them: the same bits.
class GpuBackendPoseAndSkin : public GpuBackend, public ::testing::WithParamInterface<bool> {};

TEST_P(GpuBackendPoseAndSkin, FramesInFlightMatchTheBlockingCallAndTheReference) {
    constexpr std::size_t frames = 3;
    const bool mapped = GetParam();
    Context ctx = adopt();
    PoseSkinScene sc(ctx, 2 * frames);
    ASSERT_TRUE(sc.ready());
    constexpr std::size_t I = PoseSkinScene::I;
    auto recorder = gpu::SkinRecorder::create(ctx, {frames, 1});
    ASSERT_TRUE(recorder) << recorder.error().message;

    const VkDeviceSize bytes = I * sc.mesh->positionBytes();
    std::vector<EngineBuffer*> out;
    for (std::size_t k = 0; k < 2 * frames; ++k) out.push_back(&engine->buffer(bytes));
    const auto record = [&](VkCommandBuffer cb, std::size_t k) -> Status {
        const gpu::SkinTargets targets{{out[k]->buffer, 0}, {}, {}};
        if (!mapped)
            return recorder->recordPoseAndSkin(cb, k, *sc.mesh, *sc.skeleton, sc.locals[k], I,
                                               targets);
        auto ring = recorder->mapLocals(k, *sc.skeleton, I);
        if (!ring) return ring.error();
        EXPECT_EQ(ring->size(), sc.locals[k].size());
        for (std::size_t e = 0; e < ring->size(); ++e) (*ring)[e] = gpu::pack(sc.locals[k][e]);
        return recorder->recordMappedPoseAndSkin(cb, k, *sc.mesh, *sc.skeleton, I, targets);
    };
    std::uint64_t warm = 0;
    for (std::size_t round = 0; round < 2; ++round) {  // round 1 is steady: the slots are warm
        if (round == 1) warm = gpu::creationCount();
        std::vector<VkCommandBuffer> cbs;
        for (std::size_t k = round * frames; k < (round + 1) * frames; ++k) {
            VkCommandBuffer cb = engine->begin();
            const Status st = record(cb, k);
            EXPECT_TRUE(st) << st.error().message;
            engine->barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                            VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
            cbs.push_back(cb);
        }
        if (round == 1) {
            EXPECT_EQ(gpu::creationCount(), warm) << "a steady frame created objects";
        }
        engine->submitAndWait(cbs);
    }
    EngineBuffer& blocking = engine->buffer(bytes);
    for (std::size_t k = 0; k < 2 * frames; ++k) {
        SCOPED_TRACE("frame " + std::to_string(k));
        ASSERT_TRUE(gpu::poseAndSkinInto(ctx, *sc.mesh, *sc.skeleton, sc.locals[k], I,
                                         {{blocking.buffer, 0}, {}, {}}));
        EXPECT_EQ(std::memcmp(out[k]->data, blocking.data, bytes), 0);
        const auto cpu =
            referencePoseAndSkin(sc.parents, sc.jointNodes, sc.locals[k], I, sc.meshData, sc.binds);
        std::size_t bad = 0;
        for (std::size_t v = 0; v < cpu.size(); ++v)
            for (int c = 0; c < 3; ++c)
                if (!(std::abs(out[k]->data[3 * v + c] - cpu[v][c]) <=
                      1e-4f * (1.0f + glm::length(cpu[v]))))
                    ++bad;
        EXPECT_EQ(bad, 0u);
    }
}

INSTANTIATE_TEST_SUITE_P(GpuBackend, GpuBackendPoseAndSkin, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& p) {
                             return p.param ? "mapped" : "copied";
                         });

// A slot that was not mapped, or mapped for fewer instances, is refused before anything is
// recorded; so are a skeleton of another joint count and a short target.
TEST_F(GpuBackend, MappedPoseAndSkinRefusesAnUnmappedOrSmallerSlot) {
    Context ctx = adopt();
    PoseSkinScene sc(ctx, 1);
    ASSERT_TRUE(sc.ready());
    constexpr std::size_t I = PoseSkinScene::I;
    auto recorder = gpu::SkinRecorder::create(ctx, {2, 1});
    ASSERT_TRUE(recorder) << recorder.error().message;
    EngineBuffer& out = engine->buffer(I * sc.mesh->positionBytes());
    const gpu::SkinTargets targets{{out.buffer, 0}, {}, {}};
    VkCommandBuffer cb = engine->begin();
    Status st = recorder->recordMappedPoseAndSkin(cb, 0, *sc.mesh, *sc.skeleton, I, targets);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, vqm::Errc::invalid_argument);
    EXPECT_NE(st.error().message.find("mapLocals"), std::string::npos) << st.error().message;
    ASSERT_TRUE(recorder->mapLocals(1, *sc.skeleton, I - 1));
    st = recorder->recordMappedPoseAndSkin(cb, 1, *sc.mesh, *sc.skeleton, I, targets);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, vqm::Errc::invalid_argument);
    ASSERT_TRUE(recorder->mapLocals(2, *sc.skeleton, I));  // slot 0 again
    const std::vector<std::uint32_t> fewer(sc.jointNodes.begin(), sc.jointNodes.end() - 1);
    auto other = gpu::SkinSkeleton::create(ctx, sc.parents, fewer);
    ASSERT_TRUE(other) << other.error().message;
    st = recorder->recordMappedPoseAndSkin(cb, 2, *sc.mesh, *other, I, targets);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, vqm::Errc::size_mismatch);
    st = recorder->recordMappedPoseAndSkin(cb, 2, *sc.mesh, *sc.skeleton, 2 * I, targets);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().code, vqm::Errc::invalid_argument);  // mapped for I, not 2 I
    engine->submitAndWait({cb});  // nothing was recorded: an empty command buffer runs
}

// Local to model space recorded for frames in flight into the engine's buffer, chunked (4 KiB
// bindings hold two instances): each frame against the CPU reference; nothing created per frame.
TEST_F(GpuBackend, LocalToModelFramesInFlightInTheEnginesBuffers) {
    constexpr std::size_t joints = 20, I = 7, frames = 3;
    gpu::ContextOptions options;
    options.maxBindingBytes = 4096;
    Context ctx = adopt(options);
    vqm::test::Random rng(42);
    const std::vector<std::int32_t> parents = vqm::test::randomForest(rng, int(joints), 0.1);
    gpu::LocalToModelRecorderOptions ro;
    ro.ring.framesInFlight = frames;
    ro.maxInstances = I;
    auto recorder = gpu::LocalToModelRecorder::create(ctx, parents, ro);
    ASSERT_TRUE(recorder) << recorder.error().message;
    std::vector<std::vector<VQM>> locals(frames);
    std::vector<EngineBuffer*> out;
    std::vector<VkCommandBuffer> cbs;
    const std::uint64_t before = gpu::creationCount();
    for (std::size_t k = 0; k < frames; ++k) {
        for (std::size_t e = 0; e < joints * I; ++e)
            locals[k].push_back(
                VQMd(rng.vec(-1, 1), rng.unitQuat(), rng.diagonalScale(0.8, 1.25)).cast<float>());
        out.push_back(&engine->buffer(joints * I * sizeof(VQMStd430)));
    }
    const std::uint64_t afterBuffers = gpu::creationCount();
    EXPECT_EQ(afterBuffers, before);  // the engine's buffers are not vqm's
    for (std::size_t k = 0; k < frames; ++k) {
        VkCommandBuffer cb = engine->begin();
        const Status st = recorder->record(cb, k, locals[k], I, {out[k]->buffer, 0, VK_WHOLE_SIZE});
        EXPECT_TRUE(st) << st.error().message;
        engine->barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                        VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        cbs.push_back(cb);
    }
    EXPECT_EQ(gpu::creationCount(), before) << "recording a frame created device objects";
    engine->submitAndWait(cbs);
    for (std::size_t k = 0; k < frames; ++k) {
        SCOPED_TRACE("frame " + std::to_string(k));
        std::vector<VQM> cpu(locals[k].size());
        ASSERT_TRUE((LocalToModelJob<float>{parents, nullptr, I, locals[k], cpu}.run()));
        const auto* gpuModels = reinterpret_cast<const VQMStd430*>(out[k]->data);
        std::size_t bad = 0;
        const auto near = [&](float g, float c) {
            if (!(std::abs(g - c) <= 1e-4f * (1.0f + std::abs(c)))) ++bad;
        };
        for (std::size_t e = 0; e < cpu.size(); ++e) {
            const VQMStd430 c = gpu::pack(cpu[e]);
            for (int i = 0; i < 3; ++i) near(gpuModels[e].v[i], c.v[i]);
            for (int i = 0; i < 4; ++i) near(gpuModels[e].q[i], c.q[i]);
            for (int col = 0; col < 3; ++col)
                for (int r = 0; r < 3; ++r) near(gpuModels[e].M[col][r], c.M[col][r]);
        }
        EXPECT_EQ(bad, 0u);
    }
    std::vector<VQM> wrong(3);
    VkCommandBuffer cb = engine->begin();
    const auto refused = recorder->record(cb, 0, wrong, I, {out[0]->buffer, 0, VK_WHOLE_SIZE});
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().code, Errc::size_mismatch);
    const auto tooMany = recorder->record(cb, 0, std::vector<VQM>(joints * (I + 1)), I + 1,
                                          {out[0]->buffer, 0, VK_WHOLE_SIZE});
    ASSERT_FALSE(tooMany);
    EXPECT_EQ(tooMany.error().code, Errc::invalid_argument);
    engine->submitAndWait({cb});
}

}  // namespace
