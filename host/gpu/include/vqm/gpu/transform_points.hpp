// vqm::TransformPointsJob<float> (vqm/jobs.hpp) on a Vulkan device: formula (1) over a batch of
// points, and normals by the inverse transpose. The job struct is the reference's; the device
// settings are TransformPointsOptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "vqm/gpu/compute.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/record.hpp"
#include "vqm/jobs.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::gpu {

// How the shader applies the transform. Both give formula (1); they differ by float rounding.
enum class TransformForm {
    quaternion,  // q (M r) q^-1 + v, literally (the CPU reference's order of operations)
    affine,      // [R M | v] r: the 3x4 matrix computed once on the host (vqm::gpu::packAffine)
};

// The points per invocation that pointsPerInvocation = 0 runs on `device`: 8 on CPU devices
// (lavapipe), where an SSBO access costs a loop over the SIMD lanes whatever its width, so that
// 8 packed points as 6 vec4 accesses beat 24 float accesses; 1 on every other device.
std::uint32_t defaultPointsPerInvocation(const DeviceInfo& device) noexcept;

// How the device runs a point transform. Every setting gives results that pass the same bounds
// against the reference; pointsPerInvocation changes nothing, bit for bit.
struct TransformPointsOptions {
    TransformForm form = TransformForm::quaternion;
    // Points one shader invocation transforms: 1, 4, 8 or 16, or 0 for
    // defaultPointsPerInvocation(). A tuning knob for benchmarks and tests.
    std::uint32_t pointsPerInvocation = 0;
};

// The options, then job.validate(): an unknown form or a pointsPerInvocation other than 0, 1, 4,
// 8 or 16 fails with invalid_argument; otherwise job.validate()'s Status.
Status validate(const TransformPointsJob<float>& job, const TransformPointsOptions& options = {});

// Validates, then runs `job` on `context` and waits for the result: the outputs equal the
// reference's up to float rounding (the quaternion form in the reference's order of operations),
// only x, y, z of each output record written, in place allowed as on the CPU.
//
// Any point count works: the input is cut into chunks that fit one binding, one dispatch and
// ContextOptions::chunkBytes, streamed through a ring of reusable chunk buffers. Strides 3
// (packed) and 4 (vec4) go to the device as they are; any other stride >= 3 is gathered on the
// host into the packed layout and scattered back.
//
// Errors: validate()'s (nothing written, nothing submitted); unsupported when the device's
// binding limit is below one point; after the device ran, a device error (Error::vkResult holds
// the failed call's VkResult), and the outputs may then hold partial results (chunks already
// done). On success the context's lastRunStats() holds the kernel time (timestamps) and the
// chunking.
Status run(Context& context, const TransformPointsJob<float>& job,
           const TransformPointsOptions& options = {});

// Device-resident points: `count` records of the recorder's pointStride floats (3: packed x, y,
// z; 4: x, y, z, w with w kept) in `input`, transformed by `transform` into `output`. The same
// range in both transforms in place; otherwise the records are copied from input to output and
// transformed there. Ranges are in bytes (VK_WHOLE_SIZE: to the end of the buffer); `output`'s
// offset is a multiple of minStorageBufferOffsetAlignment.
struct DevicePointBatch {
    VQM transform;
    BufferBinding input;
    BufferBinding output;
    std::size_t count = 0;
};

struct TransformPointsRecorderOptions {
    std::uint32_t pointStride = 3;  // 3 or 4
    TransformForm form = TransformForm::quaternion;
    FrameRingOptions ring;
};

// The recording form of the point transform (the contract of vqm/gpu/record.hpp): records
// batches of device-resident points into the caller's command buffer. Each batch is cut into
// chunks that fit one storage binding and one dispatch, as gpu::run cuts host arrays; the
// results equal gpu::run's (TransformForm for TransformForm, pointsPerInvocation 1) bit for bit.
//
// Movable; destroyed before its context, once no submitted frame that used it is pending.
class TransformPointsRecorder {
  public:
    // Creates the pipeline, the ring's uniforms and descriptor sets. Errc::invalid_argument for
    // a pointStride other than 3 or 4, an unknown form, or a ring of 0 frames or 0 dispatches;
    // a device error from Vulkan.
    static Result<TransformPointsRecorder> create(Context& context,
                                                  const TransformPointsRecorderOptions& options);

    TransformPointsRecorder(TransformPointsRecorder&&) noexcept;
    TransformPointsRecorder& operator=(TransformPointsRecorder&&) noexcept;
    ~TransformPointsRecorder();

    // Records the transform of every batch for frame `frame` (slot frame % framesInFlight).
    // Batches of one call are independent: no batch's output overlaps another batch's input or
    // output. Errc::invalid_argument, with nothing recorded, for a null command buffer or
    // buffer, an output offset not aligned, a range shorter than count records, an input that
    // overlaps its output without being the same range, or more chunks than
    // ring.maxDispatchesPerFrame; Errc::unsupported when one record exceeds a binding.
    Status record(VkCommandBuffer cb, std::uint64_t frame,
                  std::span<const DevicePointBatch> batches);

    // Dispatches record() takes for `batches` (the chunks), for sizing maxDispatchesPerFrame.
    std::size_t dispatchesFor(std::span<const DevicePointBatch> batches) const;

    struct Impl;

  private:
    explicit TransformPointsRecorder(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace vqm::gpu
