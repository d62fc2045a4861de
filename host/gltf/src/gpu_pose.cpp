#include "vqm/gltf/gpu_pose.hpp"

#include "vqm/gpu/local_to_model.hpp"

namespace vqm::gltf {

Status poseNodesGpu(gpu::Context& context, const Model& model,
                    std::span<const PoseRequest> requests, TimeMode mode, std::span<VQM> locals,
                    std::span<VQM> nodeModels) {
    if (auto s = sampleLocals(model, requests, mode, locals); !s) return s;
    const std::vector<std::int32_t> parents = model.parents();
    LocalToModelJob<float> job;
    job.parents = parents;
    job.instances = requests.size();
    job.locals = locals;
    job.models = nodeModels;
    return gpu::run(context, job);
}

}  // namespace vqm::gltf
