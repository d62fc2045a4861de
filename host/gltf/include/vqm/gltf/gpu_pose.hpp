// Posing many instances of a glTF skeleton on a Vulkan device: each instance with its own clip
// and time is sampled on the CPU (vqm::gltf::sampleLocals, float), then every instance's node
// tree is concatenated by vqm::gpu::run of a LocalToModelJob in one submission (up to that job's
// per-submission size, 8 x ContextOptions::chunkBytes of transforms). Built only with
// VQM_BUILD_GPU=ON (VQM_GLTF_GPU is then defined to 1).
#pragma once

#include <span>

#include "vqm/gltf/pose.hpp"
#include "vqm/gpu/context.hpp"

namespace vqm::gltf {

// nodeModels[i * nodes + n] = model-space transform of node n for requests[i]. `locals` is
// scratch of the same size (the sampled local transforms are left there). Errors: those of
// sampleLocals and of gpu::run for a LocalToModelJob (a device error for a Vulkan failure).
Status poseNodesGpu(gpu::Context& context, const Model& model,
                    std::span<const PoseRequest> requests, TimeMode mode, std::span<VQM> locals,
                    std::span<VQM> nodeModels);

// The same for blended layers (poseLayersWith): instance i samples every layer i * timeStep
// later. Errors: sampleBlendedLocals' and gpu::run's.
Status poseLayersGpu(gpu::Context& context, const Model& model, std::span<const PoseLayer> layers,
                     std::size_t instances, double timeStep, TimeMode mode, std::span<VQM> locals,
                     std::span<VQM> nodeModels);

}  // namespace vqm::gltf
