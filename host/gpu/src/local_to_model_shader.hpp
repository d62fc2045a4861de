// The host side of shaders/local_to_model.comp that more than one job needs: its push constants,
// specialization constants, and the recording of its dispatches into a command buffer over given
// buffers (host/gpu/src/local_to_model.cpp runs them in its own submissions; the posing stage of
// host/gpu/src/skinning.cpp records them into the skinning submission).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "vqm/gpu/compute.hpp"

namespace vqm::gpu::local_to_model_shader {

// Mirror of the `Push` push-constant block of shaders/local_to_model.comp.
struct PushConstants {
    std::uint32_t base = 0;          // offset  0: first invocation of this dispatch
    std::uint32_t count = 0;         // offset  4: invocations of the level/round in the chunk
    std::uint32_t joints = 0;        // offset  8: joints per instance
    std::uint32_t levelFirst = 0;    // offset 12: levels: first index into the order
    std::uint32_t levelSize = 0;     // offset 16: levels: joints in the level; jump: joints
    std::uint32_t pointerFirst = 0;  // offset 20: jump: round r's pointers in the table
};
static_assert(sizeof(PushConstants) == 24);
static_assert(offsetof(PushConstants, base) == 0);
static_assert(offsetof(PushConstants, count) == 4);
static_assert(offsetof(PushConstants, joints) == 8);
static_assert(offsetof(PushConstants, levelFirst) == 12);
static_assert(offsetof(PushConstants, levelSize) == 16);
static_assert(offsetof(PushConstants, pointerFirst) == 20);

// Specialization constant 1 of local_to_model.comp (0 is the workgroup size).
constexpr std::uint32_t kSpecMode = 1;
constexpr std::uint32_t kModeLevels = 0;
constexpr std::uint32_t kModeJump = 1;

// Where and how the dispatches of one submission go. Chunk c holds min(perChunk, instances -
// c * perChunk) whole instances and is bound by sets[c] (levels) or sets[2c + r % 2] (round r of
// pointer jumping); every dispatch covers at most maxInvocations invocations.
struct Recording {
    const ComputePipeline* pipeline = nullptr;
    const ComputeLayout* layout = nullptr;
    const DescriptorSets* sets = nullptr;
    std::uint32_t joints = 0;
    std::size_t instances = 0;
    std::size_t perChunk = 0;
    std::uint64_t maxInvocations = 0;

    std::size_t chunks() const { return (instances + perChunk - 1) / perChunk; }
    std::size_t chunkInstances(std::size_t c) const {
        return instances - c * perChunk < perChunk ? instances - c * perChunk : perChunk;
    }
};

// The shader's layout: bindings 0-3 storage buffers (data in, data out, index 0, index 1), the
// push constants above.
Result<ComputeLayout> createLayout(const Context& ctx);
// The shader's pipeline in `mode` (kModeLevels or kModeJump).
Result<ComputePipeline> createPipeline(const Context& ctx, const ComputeLayout& layout,
                                       std::uint32_t mode);

// Records the levels mode (kModeLevels): one dispatch per depth level d >= 1 of `levelStart`
// (HierarchyLevels::levelStart) and chunk, in place, with a barrier between levels. The caller
// orders what comes before and after. Returns the number of dispatches recorded.
std::size_t recordLevels(VkCommandBuffer cb, const Recording& r,
                         std::span<const std::uint32_t> levelStart);

// Records `rounds` rounds of pointer jumping (kModeJump), with a barrier between rounds. Returns
// the number of dispatches recorded.
std::size_t recordJumps(VkCommandBuffer cb, const Recording& r, std::uint32_t rounds);

}  // namespace vqm::gpu::local_to_model_shader
