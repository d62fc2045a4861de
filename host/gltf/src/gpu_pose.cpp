#include "vqm/gltf/gpu_pose.hpp"

#include "vqm/gpu/local_to_model.hpp"

namespace vqm::gltf {

Status poseNodesGpu(gpu::Context& context, const Model& model,
                    std::span<const PoseRequest> requests, TimeMode mode, std::span<VQM> locals,
                    std::span<VQM> nodeModels) {
    return poseNodesWith(model, requests, mode, locals, nodeModels,
                         [&](const LocalToModelJob<float>& job) { return gpu::run(context, job); });
}

Status poseLayersGpu(gpu::Context& context, const Model& model, std::span<const PoseLayer> layers,
                     std::size_t instances, double timeStep, TimeMode mode, std::span<VQM> locals,
                     std::span<VQM> nodeModels) {
    return poseLayersWith(
        model, layers, instances, timeStep, mode, locals, nodeModels,
        [&](const LocalToModelJob<float>& job) { return gpu::run(context, job); });
}

}  // namespace vqm::gltf
