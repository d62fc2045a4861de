// What every recording form of vqm's device jobs shares (TransformPointsRecorder, and the others
// built the same way): the caller's command buffer, the caller's buffers, and a ring of frames in
// flight for the per-frame data that the host writes at record time.
//
// The contract of a recorder's record(cb, frame, ...):
//   - `cb` is a primary or secondary command buffer in the recording state, allocated from a pool
//     of Context::queueFamily(), and is submitted by the caller after record() returns (host
//     writes made by record() are then visible to the device through the submission). Vulkan
//     gives no way to ask whether a command buffer is recording: a null `cb` fails with
//     Errc::invalid_argument, one in another state is reported by the validation layer only.
//   - Frame slot `frame % framesInFlight` holds that frame's per-frame data (uniforms,
//     descriptor sets): before recording frame k the caller has waited for the submission of
//     frame k - framesInFlight (the usual fence per frame in flight). Frames in flight so
//     recorded may run on the device while the host records the next.
//   - record() creates and allocates nothing in a steady frame: no device memory, no buffers, no
//     descriptor sets or pools, no pipelines (gpu::creationCount() stays unchanged). Everything
//     it needs is made by the recorder's create(), sized by its options.
//   - Barriers: record() orders its own commands (its copies before its dispatches, its
//     dispatches one after another where they depend). Before it, the caller makes its own
//     writes to the inputs visible to VK_PIPELINE_STAGE_TRANSFER_BIT / VK_ACCESS_TRANSFER_READ_BIT
//     and VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT / VK_ACCESS_SHADER_READ_BIT, and any earlier access
//     to the outputs finished (the recorder writes them). After it, every output byte was last
//     written at VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT with VK_ACCESS_SHADER_WRITE_BIT: one caller
//     barrier from there (to VERTEX_INPUT / VERTEX_ATTRIBUTE_READ, or TRANSFER / TRANSFER_READ)
//     is the only one needed.
//   - On failure record() has recorded nothing into `cb`.
#pragma once

#include <cstdint>

namespace vqm::gpu {

// The ring of per-frame data of a recorder.
struct FrameRingOptions {
    // Frames that may be recorded or in flight at once (>= 1).
    std::uint32_t framesInFlight = 2;
    // Dispatches one frame may record over all its batches (>= 1): a batch takes one per chunk
    // (an input larger than one storage binding or one dispatch takes several).
    std::uint32_t maxDispatchesPerFrame = 16;
};

}  // namespace vqm::gpu
