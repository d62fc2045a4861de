#include "device_copy.hpp"

#include <chrono>

#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"

namespace vqm::bench {
namespace {

using Clock = std::chrono::steady_clock;

// One copy src -> dst (after filling src the first time), in seconds.
Result<double> copyOnce(gpu::Submission& sub, gpu::TimestampQueries& queries,
                        const gpu::Buffer& src, const gpu::Buffer& dst, VkDeviceSize bytes,
                        bool fill) {
    const auto t0 = Clock::now();
    auto cb = sub.begin();
    if (!cb) return cb.error();
    if (fill) {
        vkCmdFillBuffer(*cb, src.handle(), 0, VK_WHOLE_SIZE, 0x3f800000u);
        gpu::memoryBarrier(*cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                           VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    }
    if (queries.supported()) {
        queries.reset(*cb, 0, 2);
        queries.write(*cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0);
    }
    const VkBufferCopy region{0, 0, bytes};
    vkCmdCopyBuffer(*cb, src.handle(), dst.handle(), 1, &region);
    if (queries.supported()) queries.write(*cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 1);
    if (auto r = sub.submit(); !r) return r.error();
    if (auto r = sub.wait(); !r) return r.error();
    if (!queries.supported()) return std::chrono::duration<double>(Clock::now() - t0).count();
    return queries.elapsedSeconds(0, 1);
}

}  // namespace

Result<DeviceCopyTimes> timeDeviceCopy(gpu::Context& ctx, std::uint64_t bytes, std::size_t warmups,
                                       std::size_t repetitions) {
    const VkBufferUsageFlags usage =
        VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    auto src = gpu::Buffer::create(ctx, bytes, usage, gpu::MemoryUse::device);
    if (!src) return src.error();
    auto dst = gpu::Buffer::create(ctx, bytes, usage, gpu::MemoryUse::device);
    if (!dst) return dst.error();
    auto sub = gpu::Submission::create(ctx);
    if (!sub) return sub.error();
    auto queries = gpu::TimestampQueries::create(ctx, 2);
    if (!queries) return queries.error();
    DeviceCopyTimes times;
    times.bytes = bytes;
    times.kernel = queries->supported();
    for (std::size_t run = 0; run < warmups + repetitions; ++run) {
        auto t = copyOnce(*sub, *queries, *src, *dst, bytes, run == 0);
        if (!t) return t.error();
        if (run >= warmups) times.seconds.push_back(*t);
    }
    return times;
}

}  // namespace vqm::bench
