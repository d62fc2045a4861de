// The Vulkan engine behind --device gpu|INDEX|NAME (and auto on a machine with a real GPU).
// Built only with VQM_BUILD_GPU=ON.
#pragma once

#include <memory>
#include <string>

#include "engines.hpp"
#include "vqm/gpu/context.hpp"

namespace vqm::cli {

// vqm::gpu::run of a TransformPointsJob<float> (options.form, affine by default, and
// options.pointsPerInvocation) on `context`, which the engine keeps for every batch of the
// command.
//
// Double precision uses the local-origin trick: for each batch, o = the centre of the bounding
// box of its finite points (in double); the GPU transforms the float offsets r - o by the linear
// part R M alone, and the host adds T(o) back in double: T(r) = R M (r - o) + T(o). The error is
// then float rounding of |M| |r - o| instead of |M| |r| + |v| (see errorBound): near-full
// accuracy for a batch that is small compared with its distance from the origin (geographic
// or scanned data far from 0), float accuracy of the extent otherwise.
//
// With `sink`, a validation message seen so far fails the batch. The engine runs one point
// first, so that pipeline creation is not timed as part of the first batch.
std::unique_ptr<PointEngine> makeGpuEngine(gpu::Context context,
                                           std::shared_ptr<ValidationSink> sink = {},
                                           const EngineOptions& options = {});

// A context on the Vulkan device `index` (as DevicePlan::index), with the Khronos validation
// layer on and reporting to `sink` when given (as openEngine does). The error is one line.
Result<gpu::Context> openVulkanContext(std::uint32_t index,
                                       const std::shared_ptr<ValidationSink>& sink,
                                       gpu::ContextOptions options = {});

// How --summary names a Vulkan device: "lavapipe: llvmpipe (LLVM 15.0.6, 256 bits)" for Mesa's
// software device, "vulkan discrete [1]: NVIDIA H100 80GB HBM3" otherwise.
std::string gpuDeviceLabel(const gpu::DeviceInfo& info);

}  // namespace vqm::cli
