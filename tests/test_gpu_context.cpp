// The Vulkan runtime: device enumeration and selection, errors that say why, the validation
// messenger, the on-disk pipeline cache, buffers and the compute helpers. Validation is on in
// every test that opens a context, and any message fails the test (GpuTest::TearDown).
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/transform_points.hpp"
#include "vqm/gpu/vk.hpp"
#include "vqm_gpu_test_support.hpp"

namespace {

using namespace vqm;
using namespace vqm::gpu;
using vqm::test::gpu::GpuTest;

class gpu_context : public GpuTest {};

TEST(gpu_vk, CheckNamesTheCallAndTheResult) {
    const Status s = check(VK_ERROR_OUT_OF_DEVICE_MEMORY, "vkCreateBuffer");
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, Errc::out_of_device_memory);
    EXPECT_EQ(s.error().vkResult, static_cast<std::int32_t>(VK_ERROR_OUT_OF_DEVICE_MEMORY));
    EXPECT_EQ(s.error().message, "vkCreateBuffer failed: VK_ERROR_OUT_OF_DEVICE_MEMORY");
    const Status lost = check(VK_ERROR_DEVICE_LOST, "vkQueueSubmit");
    ASSERT_FALSE(lost);
    EXPECT_EQ(lost.error().code, Errc::device_lost);
    EXPECT_EQ(lost.error().vkResult, static_cast<std::int32_t>(VK_ERROR_DEVICE_LOST));
    const Status other = check(VK_ERROR_OUT_OF_HOST_MEMORY, "vkCreateFence");
    ASSERT_FALSE(other);
    EXPECT_EQ(other.error().code, Errc::device);
    EXPECT_EQ(other.error().vkResult, static_cast<std::int32_t>(VK_ERROR_OUT_OF_HOST_MEMORY));
    for (Errc c : {Errc::device, Errc::no_vulkan, Errc::no_suitable_device,
                   Errc::out_of_device_memory, Errc::device_lost})
        EXPECT_TRUE(isDeviceError(c)) << errcName(c);
    EXPECT_FALSE(isDeviceError(Errc::unsupported));
    EXPECT_TRUE(check(VK_SUCCESS, "vkQueueSubmit"));
    // Status values are the caller's to handle, not errors.
    EXPECT_TRUE(check(VK_TIMEOUT, "vkWaitForFences"));
    EXPECT_TRUE(check(VK_INCOMPLETE, "vkEnumeratePhysicalDevices"));
    const Status unknown = check(static_cast<VkResult>(-12345), "vkFoo");
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().message, "vkFoo failed: VkResult(-12345)");
}

TEST(gpu_vk, UniqueHandleIsMoveOnlyAndEmptiesTheSource) {
    static_assert(!std::is_copy_constructible_v<UniqueBuffer>);
    static_assert(std::is_nothrow_move_constructible_v<UniqueBuffer>);
    static_assert(!std::is_copy_constructible_v<Buffer>);
    UniqueFence a;
    EXPECT_FALSE(a);
    UniqueFence b(std::move(a));
    EXPECT_FALSE(b);
}

TEST_F(gpu_context, EnumeratesEveryDeviceWithItsLimits) {
    auto devices = Context::enumerateDevices();
    ASSERT_TRUE(devices) << devices.error().message;
    ASSERT_FALSE(devices->empty());
    bool usable = false;
    for (std::size_t i = 0; i < devices->size(); ++i) {
        const DeviceInfo& d = (*devices)[i];
        SCOPED_TRACE(d.describe());
        EXPECT_EQ(d.index, i);
        EXPECT_FALSE(d.name.empty());
        EXPECT_GT(d.apiVersion, 0u);
        EXPECT_FALSE(d.heaps.empty());
        EXPECT_GT(d.maxStorageBufferRange, 0u);
        EXPECT_GT(d.maxComputeWorkGroupCountX, 0u);
        EXPECT_GT(d.maxComputeWorkGroupInvocations, 0u);
        EXPECT_NE(d.describe().find(d.name), std::string::npos);
        usable = usable || d.refusal.empty();
    }
    EXPECT_TRUE(usable) << "no device can run vqm";
}

TEST_F(gpu_context, OpensTheBestDeviceWithValidation) {
    Context& ctx = open();
    const DeviceInfo& d = ctx.deviceInfo();
    EXPECT_TRUE(d.refusal.empty());
    EXPECT_NE(ctx.device(), VK_NULL_HANDLE);
    EXPECT_NE(ctx.queue(), VK_NULL_HANDLE);
    EXPECT_NE(ctx.pipelineCache(), VK_NULL_HANDLE);
    EXPECT_GE(d.apiVersion, VK_API_VERSION_1_1);
    EXPECT_GT(ctx.workgroupSize(), 1u);
    EXPECT_LE(ctx.workgroupSize(), d.maxComputeWorkGroupInvocations);
    EXPECT_EQ(ctx.maxBindingBytes(), d.maxStorageBufferRange);
    EXPECT_EQ(ctx.maxGroupsPerDispatch(), d.maxComputeWorkGroupCountX);
    // Unified-memory devices (lavapipe) take the direct path unless told to stage.
    EXPECT_EQ(ctx.directMemory(), d.unifiedMemory);
    if (d.type == DeviceType::cpu) {
        EXPECT_TRUE(ctx.directMemory());
        EXPECT_GT(ctx.timestampValidBits(), 0u);
    }
    // The best device outranks every other usable one.
    const auto rank = [](DeviceType t) {
        return t == DeviceType::discrete      ? 4
               : t == DeviceType::integrated  ? 3
               : t == DeviceType::virtual_gpu ? 2
               : t == DeviceType::cpu         ? 1
                                              : 0;
    };
    for (const auto& other : ctx.devices())
        if (other.refusal.empty()) {
            EXPECT_GE(rank(d.type), rank(other.type)) << other.describe();
        }
}

TEST_F(gpu_context, SelectsByIndexNameAndType) {
    auto devices = Context::enumerateDevices();
    ASSERT_TRUE(devices) << devices.error().message;
    const DeviceInfo& first = devices->front();

    auto o = options();
    o.device = DeviceSelector::byIndex(0);
    EXPECT_EQ(open(o).deviceInfo().index, 0u);

    // A case-insensitive substring of the name.
    std::string part = first.name.substr(0, std::min<std::size_t>(first.name.size(), 5));
    for (char& c : part) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    o.device = DeviceSelector::byName(part);
    EXPECT_NE(open(o).deviceInfo().name.find(first.name.substr(0, part.size())), std::string::npos);

    o.device = DeviceSelector::byType(first.type);
    EXPECT_EQ(open(o).deviceInfo().type, first.type);
}

TEST_F(gpu_context, ForceStagingTurnsTheDirectPathOff) {
    auto o = options();
    o.forceStaging = true;
    EXPECT_FALSE(open(o).directMemory());
}

// Selection over a made-up device list: a refused device is never picked, and every refused
// device's reason is kept in Error::refusals beside the one-line message.
TEST(gpu_select, RefusedDevicesKeepTheirReasons) {
    std::vector<DeviceInfo> devices(3);
    for (std::uint32_t i = 0; i < 3; ++i) devices[i].index = i;
    devices[0].name = "old-gpu";
    devices[0].type = DeviceType::discrete;
    devices[0].refusal = "Vulkan 1.0.0 is below the 1.1 that vqm needs";
    devices[1].name = "soft";
    devices[1].type = DeviceType::cpu;
    devices[2].name = "no-queue";
    devices[2].type = DeviceType::integrated;
    devices[2].refusal = "no compute queue";

    auto best = selectDevice(DeviceSelector::best(), devices);
    ASSERT_TRUE(best) << best.error().message;
    EXPECT_EQ(*best, 1u);  // the only usable one, though it ranks last

    const std::vector<std::string> reasons = {
        "[0] old-gpu: Vulkan 1.0.0 is below the 1.1 that vqm needs",
        "[2] no-queue: no compute queue"};
    auto byIndex = selectDevice(DeviceSelector::byIndex(2), devices);
    ASSERT_FALSE(byIndex);
    EXPECT_EQ(byIndex.error().code, Errc::no_suitable_device);
    EXPECT_EQ(byIndex.error().message, "device [2] no-queue cannot run vqm: no compute queue");
    EXPECT_EQ(byIndex.error().refusals, reasons);

    auto byType = selectDevice(DeviceSelector::byType(DeviceType::discrete), devices);
    ASSERT_FALSE(byType);
    EXPECT_EQ(byType.error().code, Errc::no_suitable_device);
    EXPECT_EQ(
        byType.error().message.rfind("no usable Vulkan device of type discrete; 3 devices:", 0), 0u)
        << byType.error().message;
    EXPECT_EQ(byType.error().refusals, reasons);

    devices[0].refusal.clear();
    devices[2].refusal.clear();
    auto none = selectDevice(DeviceSelector::byName("nothing"), devices);
    ASSERT_FALSE(none);
    EXPECT_TRUE(none.error().refusals.empty());
}

TEST_F(gpu_context, MissingIndexListsTheDevices) {
    ContextOptions o;
    o.device = DeviceSelector::byIndex(99);
    auto c = Context::create(o);
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().code, Errc::no_suitable_device);
    EXPECT_EQ(c.error().vkResult, 0);
    const std::string& m = c.error().message;
    EXPECT_NE(m.find("device index 99 does not exist"), std::string::npos) << m;
    auto devices = Context::enumerateDevices();
    ASSERT_TRUE(devices);
    for (const auto& d : *devices) {
        EXPECT_NE(m.find("[" + std::to_string(d.index) + "] " + d.name), std::string::npos) << m;
    }
}

TEST_F(gpu_context, NameMatchingNothingListsTheDevices) {
    ContextOptions o;
    o.device = DeviceSelector::byName("no-such-gpu-9000");
    auto c = Context::create(o);
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().code, Errc::no_suitable_device);
    const std::string& m = c.error().message;
    EXPECT_NE(m.find("\"no-such-gpu-9000\""), std::string::npos) << m;
    EXPECT_NE(m.find("[0] "), std::string::npos) << m;
}

// Every device type, in any configuration: a type with a usable device opens one of that type;
// a type without one is refused with a message that names the type.
TEST_F(gpu_context, TypeMatchingNothingSaysSo) {
    auto devices = Context::enumerateDevices();
    ASSERT_TRUE(devices);
    for (DeviceType t :
         {DeviceType::discrete, DeviceType::integrated, DeviceType::virtual_gpu, DeviceType::cpu}) {
        SCOPED_TRACE(deviceTypeName(t));
        bool present = false;
        for (const auto& d : *devices) present = present || (d.type == t && d.refusal.empty());
        auto o = options();
        o.device = DeviceSelector::byType(t);
        if (present) {
            EXPECT_EQ(open(o).deviceInfo().type, t);
            closeAndCheck();
        } else {
            auto c = Context::create(o);
            ASSERT_FALSE(c);
            EXPECT_EQ(c.error().code, Errc::no_suitable_device);
            EXPECT_NE(c.error().message.find(std::string("of type ") + deviceTypeName(t)),
                      std::string::npos)
                << c.error().message;
        }
    }
}

// Points the loader at a driver manifest that does not exist: no ICD, so no device.
TEST_F(gpu_context, NoDriverGivesAClearError) {
    const char* vars[] = {"VK_DRIVER_FILES", "VK_ICD_FILENAMES"};
    std::string saved[2];
    bool had[2] = {};
    for (int i = 0; i < 2; ++i) {
        if (const char* v = std::getenv(vars[i])) {
            had[i] = true;
            saved[i] = v;
        }
        setenv(vars[i], "/nonexistent/vqm_no_such_icd.json", 1);
    }
    auto c = Context::create();
    auto e = Context::enumerateDevices();
    for (int i = 0; i < 2; ++i) {
        if (had[i])
            setenv(vars[i], saved[i].c_str(), 1);
        else
            unsetenv(vars[i]);
    }
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().code, Errc::no_vulkan);
    EXPECT_NE(c.error().message.find(
                  "no Vulkan device found: is mesa-vulkan-drivers (lavapipe) installed?"),
              std::string::npos)
        << c.error().message;
    ASSERT_FALSE(e);
    EXPECT_NE(e.error().message.find("no Vulkan device found"), std::string::npos)
        << e.error().message;
}

TEST_F(gpu_context, WorkgroupSizeAboveTheLimitIsRefused) {
    auto o = options();
    o.workgroupSize = 1u << 20;
    auto c = Context::create(o);
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().code, Errc::invalid_argument);
}

// The machinery that fails every GPU test on a validation message must itself see messages:
// provoke one (a buffer with no usage flags, VUID-VkBufferCreateInfo-usage-requiredbitmask).
TEST_F(gpu_context, TheMessengerCatchesValidationErrors) {
    Context& ctx = open();
    VkBufferCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    info.size = 64;
    info.usage = 0;
    VkBuffer b = VK_NULL_HANDLE;
    const VkResult r = vkCreateBuffer(ctx.device(), &info, nullptr, &b);
    if (r == VK_SUCCESS) vkDestroyBuffer(ctx.device(), b, nullptr);
    EXPECT_GE(ctx.validationMessageCount(), 1u);
    const auto messages = ctx.validationMessages();
    ASSERT_FALSE(messages.empty());
    EXPECT_EQ(messages.front().severity, ValidationMessage::Severity::error);
    EXPECT_NE(messages.front().id.find("usage"), std::string::npos) << messages.front().id;
    ctx.clearValidationMessages();
    EXPECT_EQ(ctx.validationMessageCount(), 0u);
    // Expected here: clear the fixture's log too, so that TearDown checks only what follows.
    log_->take();
}

TEST_F(gpu_context, BuffersMapFlushAndInvalidate) {
    Context& ctx = open();
    auto zero = Buffer::create(ctx, 0, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryUse::upload);
    ASSERT_FALSE(zero);
    EXPECT_EQ(zero.error().code, Errc::invalid_argument);
    for (MemoryUse use : {MemoryUse::upload, MemoryUse::readback, MemoryUse::shared}) {
        if (use == MemoryUse::shared && !ctx.deviceInfo().unifiedMemory) continue;
        auto b = Buffer::create(ctx, 1000, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, use);
        ASSERT_TRUE(b) << b.error().message;
        ASSERT_NE(b->mapped(), nullptr);
        EXPECT_EQ(b->size(), 1000u);
        std::memset(b->mapped(), 0x5a, 1000);
        EXPECT_TRUE(b->flush(3, 500));
        EXPECT_TRUE(b->invalidate(999, 1));
        Buffer moved = std::move(*b);
        EXPECT_NE(moved.mapped(), nullptr);
        EXPECT_EQ(b->mapped(), nullptr);
        EXPECT_FALSE(*b);
    }
    auto dev = Buffer::create(ctx, 256, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryUse::device);
    ASSERT_TRUE(dev) << dev.error().message;
    EXPECT_EQ(dev->mapped(), nullptr);
}

TEST_F(gpu_context, PushConstantsAboveTheLimitAreRefused) {
    Context& ctx = open();
    auto l = ComputeLayout::create(ctx, {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                   ctx.limits().maxPushConstantsSize + 4);
    ASSERT_FALSE(l);
    EXPECT_EQ(l.error().code, Errc::invalid_argument);
    auto ok = ComputeLayout::create(
        ctx, {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER}, 8);
    ASSERT_TRUE(ok) << ok.error().message;
    EXPECT_EQ(ok->bindings().size(), 2u);
}

TEST_F(gpu_context, SubmissionWaitsAndReportsTimestamps) {
    Context& ctx = open();
    auto sub = Submission::create(ctx);
    ASSERT_TRUE(sub) << sub.error().message;
    auto ts = TimestampQueries::create(ctx, 2);
    ASSERT_TRUE(ts) << ts.error().message;
    EXPECT_TRUE(sub->wait());  // nothing pending
    auto cb = sub->begin();
    ASSERT_TRUE(cb) << cb.error().message;
    ts->reset(*cb, 0, 2);
    ts->write(*cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
    ts->write(*cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
    ASSERT_TRUE(sub->submit());
    EXPECT_TRUE(sub->pending());
    ASSERT_TRUE(sub->wait());
    EXPECT_FALSE(sub->pending());
    if (ts->supported()) {
        auto t = ts->elapsedSeconds(0, 1);
        ASSERT_TRUE(t) << t.error().message;
        EXPECT_GE(*t, 0.0);
        EXPECT_LT(*t, 1.0);
    }
    // A second round on the same command buffer.
    ASSERT_TRUE(sub->begin());
    ASSERT_TRUE(sub->submit());
    EXPECT_TRUE(sub->wait());
    EXPECT_FALSE(sub->submit()) << "submit without begin";
}

// ---------------------------------------------------------------------------------------------
// The pipeline cache on disk.

class gpu_pipeline_cache : public GpuTest {
  protected:
    void SetUp() override {
        dir_ = std::filesystem::path(VQM_BINARY_DIR) / "gpu-test-cache" /
               (std::string("case-") +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::remove_all(dir_);
    }
    void TearDown() override {
        GpuTest::TearDown();
        std::filesystem::remove_all(dir_);
    }
    ContextOptions cacheOptions() const {
        auto o = options();
        o.pipelineCacheDir = dir_;
        return o;
    }
    // Builds a pipeline (by running a one-point job) so that the cache has something in it.
    static void runOnePoint(Context& ctx) {
        std::vector<float> p = {1.0f, 2.0f, 3.0f}, out(3);
        vqm::TransformPointsJob<float> job;
        job.input = vqm::packed(std::span<const float>(p));
        job.output = vqm::packed(std::span<float>(out));
        const auto status = vqm::gpu::run(ctx, job);
        ASSERT_TRUE(status) << status.error().message;
        EXPECT_EQ(out, p);  // the identity is exact
    }
    std::filesystem::path writeValidCache() {
        Context& ctx = open(cacheOptions());
        EXPECT_EQ(ctx.pipelineCacheLoadStatus(), "absent");
        runOnePoint(ctx);
        EXPECT_TRUE(ctx.savePipelineCache());
        const auto file = ctx.pipelineCacheFile();
        EXPECT_TRUE(std::filesystem::is_regular_file(file)) << file;
        context_.reset();  // closing saves the cache again: before the test edits the file
        return file;
    }
    static std::vector<char> read(const std::filesystem::path& f) {
        std::ifstream in(f, std::ios::binary);
        return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    }
    static void write(const std::filesystem::path& f, const std::vector<char>& bytes) {
        std::ofstream out(f, std::ios::binary | std::ios::trunc);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    std::filesystem::path dir_;
};

TEST_F(gpu_pipeline_cache, IsSavedAndLoadedBack) {
    const auto file = writeValidCache();
    EXPECT_EQ(file.parent_path(), dir_);
    // The file name carries the device's identity.
    EXPECT_NE(file.filename().string().find("pipeline-"), std::string::npos);
    Context& again = open(cacheOptions());
    EXPECT_EQ(again.pipelineCacheLoadStatus(), "loaded");
    runOnePoint(again);
    // No temporary file is left behind.
    for (const auto& e : std::filesystem::directory_iterator(dir_))
        EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
}

TEST_F(gpu_pipeline_cache, IsAlsoWrittenWhenTheContextCloses) {
    std::filesystem::path file;
    {
        Context& ctx = open(cacheOptions());
        runOnePoint(ctx);
        file = ctx.pipelineCacheFile();
        context_.reset();
    }
    EXPECT_TRUE(std::filesystem::is_regular_file(file));
    EXPECT_EQ(open(cacheOptions()).pipelineCacheLoadStatus(), "loaded");
}

TEST_F(gpu_pipeline_cache, CorruptFileIsIgnored) {
    const auto file = writeValidCache();
    auto bytes = read(file);
    ASSERT_GT(bytes.size(), 48u);

    auto flipped = bytes;
    flipped.back() = static_cast<char>(flipped.back() ^ 0x40);  // payload: checksum mismatch
    write(file, flipped);
    Context& a = open(cacheOptions());
    EXPECT_EQ(a.pipelineCacheLoadStatus().rfind("ignored", 0), 0u) << a.pipelineCacheLoadStatus();
    runOnePoint(a);
    context_.reset();

    write(file, std::vector<char>(bytes.begin(), bytes.begin() + 40));  // truncated
    EXPECT_EQ(open(cacheOptions()).pipelineCacheLoadStatus().rfind("ignored", 0), 0u);
    context_.reset();  // (closing saves a good cache over the file)

    write(file, std::vector<char>(4096, 'x'));  // not ours at all
    EXPECT_EQ(open(cacheOptions()).pipelineCacheLoadStatus(), "ignored: not a vqm pipeline cache");
    runOnePoint(*context_);
}

TEST_F(gpu_pipeline_cache, ForeignDeviceFileIsIgnored) {
    const auto file = writeValidCache();
    auto bytes = read(file);
    bytes[16] = static_cast<char>(bytes[16] ^ 0xff);  // pipelineCacheUUID of another driver
    write(file, bytes);
    Context& ctx = open(cacheOptions());
    EXPECT_EQ(ctx.pipelineCacheLoadStatus(), "ignored: made by another device or driver");
    runOnePoint(ctx);
}

TEST_F(gpu_pipeline_cache, CanBeTurnedOff) {
    auto o = cacheOptions();
    o.pipelineCache = false;
    Context& ctx = open(o);
    EXPECT_EQ(ctx.pipelineCacheLoadStatus(), "disabled");
    EXPECT_TRUE(ctx.pipelineCacheFile().empty());
    EXPECT_TRUE(ctx.savePipelineCache());
    runOnePoint(ctx);
    context_.reset();
    EXPECT_FALSE(std::filesystem::exists(dir_));
}

}  // namespace
