// vqm::LocalToModelJob<float> (vqm/jobs.hpp) on a Vulkan device: local to model space for many
// instances of one joint hierarchy, with the exact composition law of MATH.md 3.5. The job
// struct is the reference's; the device settings are LocalToModelOptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "vqm/gpu/compute.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/record.hpp"
#include "vqm/hierarchy.hpp"
#include "vqm/jobs.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::gpu {

// How the device walks the hierarchy. Both give the same model transforms up to float rounding
// (the law is associative, MATH.md 3.5); they differ in the number of dispatches and the work.
enum class HierarchyStrategy {
    automatic,  // chooseHierarchyStrategy() picks one
    // One dispatch per depth level d >= 1 over (instances x joints at depth d), in place:
    // models[i][j] = compose(models[i][parent(j)], locals[i][j]). levelCount - 1 dispatches; every
    // joint composed once.
    levels,
    // Pointer jumping: A_j = local_j, P_j = parent_j; each round A_j <- compose(A_{P_j}, A_j) and
    // P_j <- P_{P_j} where P_j >= 0. ceil(log2(levelCount)) rounds, each over every joint of
    // every instance: O(log depth) dispatches for O(n log depth) work.
    pointerJumping,
};

// "automatic", "levels", "pointer-jumping".
const char* hierarchyStrategyName(HierarchyStrategy strategy) noexcept;

// Pointer-jumping rounds for a hierarchy of `levelCount` depth levels: the smallest r with
// 2^r >= levelCount (0 for a forest of roots), so that after r rounds every joint's pointer has
// jumped past its root.
std::uint32_t pointerJumpingRounds(std::size_t levelCount) noexcept;

// The strategy HierarchyStrategy::automatic runs for `instances` instances of a hierarchy of
// `joints` joints in `levelCount` levels, by a cost model: levels take levelCount - 1 dispatches
// and n = instances x joints composes, pointer jumping r = pointerJumpingRounds(levelCount)
// dispatches and r n composes, and one dispatch costs as much as a fixed number of composes (the
// constant is in local_to_model.cpp; its measurement in bench/NOTES.md). Pointer jumping is also
// chosen whatever the model says past 16,384 levels, so that depth never costs a dispatch per
// level. Never returns automatic.
HierarchyStrategy chooseHierarchyStrategy(std::size_t levelCount, std::size_t joints,
                                          std::size_t instances) noexcept;

// How the device runs a local-to-model job.
struct LocalToModelOptions {
    HierarchyStrategy strategy = HierarchyStrategy::automatic;
};

// The options, then job.validate(): an unknown strategy fails with unsupported; otherwise
// job.validate()'s Status.
Status validate(const LocalToModelJob<float>& job, const LocalToModelOptions& options = {});

// Validates, then runs `job` on `context` and waits for the result: the model transforms equal
// the reference's up to float rounding.
//
// Errors (nothing is written to `models`, nothing is submitted): validate()'s; unsupported for
// one instance larger than a storage binding, or pointerJumping forced where its pointer table
// (rounds x joints x 4 bytes) exceeds one binding (automatic then takes levels). After the device
// ran, a device error (Error::vkResult holds the failed call's VkResult); `models` may then hold
// partial results.
//
// All instances go to the device in one submission up to 8 x ContextOptions::chunkBytes of
// transforms (more are split into submissions of that size, one after another). Within a
// submission the instances are cut into chunks that fit one storage binding
// (Context::maxBindingBytes(), 80 bytes per transform), and every dispatch into pieces of at
// most Context::maxGroupsPerDispatch() workgroups, so no device limit reaches the caller; one
// instance must fit one binding. Inputs are written straight into mapped device memory on
// unified-memory devices and staged otherwise.
//
// On success the context's lastRunStats() holds the GPU time of the dispatches (timestamps), the
// dispatch, chunk and submission counts and whether it staged.
Status run(Context& context, const LocalToModelJob<float>& job,
           const LocalToModelOptions& options = {});

struct LocalToModelRecorderOptions {
    FrameRingOptions ring;  // maxDispatchesPerFrame is not used: the chunks follow maxInstances
    std::size_t maxInstances = 1;  // instances one frame may record
};

// The recording form of the local-to-model job (the contract of vqm/gpu/record.hpp), by levels:
// for one hierarchy, made once, each frame's locals (instances x joints, instance-major) are
// packed at record time into the frame's slot of a ring, copied into the caller's `models`
// range and composed there in place, chunked per storage binding, by the commands gpu::run
// records for HierarchyStrategy::levels (the same function, shader and law). `models` receives
// instances x joints transforms in the shader's layout, vqm::VQMStd430 (80 bytes each,
// vqm/std430.hpp); its offset is a multiple of minStorageBufferOffsetAlignment.
//
// Movable; destroyed before its context, once no submitted frame that used it is pending.
class LocalToModelRecorder {
  public:
    // Errors: analyzeHierarchy()'s for `parents`; invalid_argument for a ring of 0 frames;
    // unsupported when one instance does not fit a storage binding; a device error.
    static Result<LocalToModelRecorder> create(Context& context,
                                               std::span<const std::int32_t> parents,
                                               const LocalToModelRecorderOptions& options);

    LocalToModelRecorder(LocalToModelRecorder&&) noexcept;
    LocalToModelRecorder& operator=(LocalToModelRecorder&&) noexcept;
    ~LocalToModelRecorder();

    // Errors, with nothing recorded: size_mismatch when locals.size() != instances x joints;
    // invalid_argument for a null command buffer or models buffer, more instances than
    // maxInstances, a misaligned offset or a range too short. Non-finite locals pass through.
    Status record(VkCommandBuffer cb, std::uint64_t frame, std::span<const VQM> locals,
                  std::size_t instances, const BufferBinding& models);

    struct Impl;

  private:
    explicit LocalToModelRecorder(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace vqm::gpu
