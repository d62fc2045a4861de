// Buffers and descriptor sets that a job's state (Context::JobState) keeps between runs and grows
// on demand, never shrinking them (host/gpu/src/local_to_model.cpp and host/gpu/src/skinning.cpp),
// and the frame every job's run shares (runTimed).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <new>
#include <string>
#include <utility>

#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/result.hpp"

namespace vqm::gpu::job_buffers {

// `n` rounded up to a multiple of 16 (a vec4: where the next array of a shared buffer starts).
constexpr VkDeviceSize align16(VkDeviceSize n) {
    return (n + 15) / 16 * 16;
}

// Grows `b` to at least `bytes` of `use` memory; `held` is the memory `b` was made with (set
// here). A buffer that is too small or of other memory is replaced, and freed before its
// replacement is allocated so that memory stays bounded by one set.
inline Status grow(const Context& ctx, Buffer& b, VkDeviceSize bytes, VkBufferUsageFlags usage,
                   MemoryUse use, MemoryUse& held) {
    if (b && b.size() >= bytes && held == use) return {};
    b = {};
    auto n = Buffer::create(ctx, bytes, usage, use);
    if (!n) return n.error();
    b = std::move(*n);
    held = use;
    return {};
}

// Grows `sets` to at least `count` sets of `layout` (all replaced, the old ones freed first).
inline Status growSets(const Context& ctx, DescriptorSets& sets, const ComputeLayout& layout,
                       std::size_t count) {
    if (sets.size() >= count) return {};
    sets = {};
    auto s = DescriptorSets::create(ctx, layout, static_cast<std::uint32_t>(count));
    if (!s) return s.error();
    sets = std::move(*s);
    return {};
}

// The begin/end timestamp pair and the one submission of a job that keeps one in flight.
inline Status createSubmission(const Context& ctx, TimestampQueries& timestamps,
                               Submission& submission) {
    auto ts = TimestampQueries::create(ctx, 2);
    if (!ts) return ts.error();
    timestamps = std::move(*ts);
    auto sub = Submission::create(ctx);
    if (!sub) return sub.error();
    submission = std::move(*sub);
    return {};
}

// The frame of a job's run after validation: `body(stats)` does the work; a std::bad_alloc
// becomes Errc::device "out of host memory while running <what>"; on success the context's
// lastRunStats() is set, with the wall time since `start`.
template <typename Body>
Status runTimed(Context& ctx, std::chrono::steady_clock::time_point start, const char* what,
                Body&& body) {
    RunStats stats;
    stats.staged = !ctx.directMemory();
    try {
        if (auto s = body(stats); !s) return s;
    } catch (const std::bad_alloc&) {
        return makeError(Errc::device, std::string("out of host memory while running ") + what);
    }
    stats.wallSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ctx.setLastRunStats(stats);
    return {};
}

}  // namespace vqm::gpu::job_buffers
