// vqm::TransformPointsJob<float> (vqm/jobs.hpp) on a Vulkan device: formula (1) over a batch of
// points, and normals by the inverse transpose. The job struct is the reference's; the device
// settings are TransformPointsOptions.
#pragma once

#include <cstdint>

#include "vqm/gpu/context.hpp"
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

}  // namespace vqm::gpu
