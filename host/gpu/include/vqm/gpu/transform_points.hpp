// The GPU twin of vqm::TransformPointsJob<float>: formula (1) over a batch of points, and
// normals by the inverse transpose, on a Vulkan device.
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

// Same fields and rules as vqm::TransformPointsJob<float> (see vqm/jobs.hpp): output[i] =
// transform(input[i]); normalsOut[i] = normalize(R M^-T normalsIn[i]) when normals are given
// (leave both empty otherwise). input and output may be the same array; any other overlap is
// refused. Only x, y, z of each output record are written: the rest of a record (w of a vec4,
// other interleaved fields) is left as it was, as on the CPU. On failure outputs may hold partial
// results (chunks already done).
//
// Any point count works: the input is cut into chunks that fit one binding, one dispatch and
// ContextOptions::chunkBytes, streamed through a ring of reusable chunk buffers.
// Layouts: stride 3 (packed x, y, z) and stride 4 (vec4) go to the device as they are; any other
// stride >= 3 is gathered on the host into the packed layout while it is copied to the device,
// and scattered back (so every StridedPoints the CPU job accepts works here too).
struct TransformPointsJob;

// The points per invocation that pointsPerInvocation = 0 runs on `device`: 8 on CPU devices
// (lavapipe), where an SSBO access costs a loop over the SIMD lanes whatever its width, so 8
// packed points as 6 vec4 accesses beat 24 float accesses (about 3x); 1 elsewhere, until
// bench/gpu-check.sh has measured a real GPU. Measured in bench/bench_gpu.cpp (bench/NOTES.md,
// GPU section).
std::uint32_t defaultPointsPerInvocation(const DeviceInfo& device) noexcept;

struct TransformPointsJob {
    VQM transform;
    StridedPoints<const float> input;
    StridedPoints<float> output;
    StridedPoints<const float> normalsIn;
    StridedPoints<float> normalsOut;
    TransformForm form = TransformForm::quaternion;
    // Points one shader invocation transforms: 1, 4, 8 or 16, or 0 for the default
    // (defaultPointsPerInvocation()). A tuning knob for benchmarks and tests: every value gives
    // the same results, bit for bit. Any other value fails validate() with invalid_argument.
    std::uint32_t pointsPerInvocation = 0;

    // The CPU twin's validation, plus the form and pointsPerInvocation.
    Status validate() const;
    // Validates, then runs on `context` and waits for the result. On success the context's
    // lastRunStats() holds the kernel time (timestamps) and the chunking.
    Status run(Context& context) const;

    // The CPU twin with the same fields.
    vqm::TransformPointsJob<float> cpu() const {
        return {transform, input, output, normalsIn, normalsOut};
    }
};

}  // namespace vqm::gpu
