// Buffers and descriptor sets that a job's state (Context::JobState) keeps between runs and grows
// on demand, never shrinking them: host/gpu/src/local_to_model.cpp and host/gpu/src/skinning.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "vqm/gpu/buffer.hpp"
#include "vqm/gpu/compute.hpp"
#include "vqm/result.hpp"

namespace vqm::gpu::job_buffers {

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

}  // namespace vqm::gpu::job_buffers
