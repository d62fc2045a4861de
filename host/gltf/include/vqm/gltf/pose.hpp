// Sampling glTF animations into local transforms, and posing: local to model space with the CPU
// reference hierarchy job (vqm::LocalToModelJob), joint globals and joint matrices of a skin.
// The GPU twin of the posing step for many instances is in vqm/gltf/gpu_pose.hpp.
//
// Sampling follows glTF 2.0 (Animations, Appendix C): before the first key a sampler holds its
// first value and after the last its last; LINEAR interpolates translation and scale linearly
// and rotation by shortest-arc slerp; STEP holds the previous key; CUBICSPLINE is the Hermite
// spline of the keys' in- and out-tangents scaled by the key interval, a rotation normalised
// afterwards. Every node that no channel animates keeps its rest transform (a matrix node its
// polar-decomposed matrix), and an animated node's untouched parts keep their rest values.
// Sampling is in double; the float overloads round the double result once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "vqm/gltf/model.hpp"
#include "vqm/jobs.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::gltf {

enum class TimeMode {
    clamp,  // times before the clip's start or after its end hold the first or last pose
    loop,   // time wraps into [start, end) of the clip (start + ((t - start) mod length))
};

// The time in seconds at which `animation` is sampled for a requested `time`.
double clipTime(const Animation& animation, double time, TimeMode mode);

// One pose request: animation index (-1: the rest pose, no animation) and time in seconds.
struct PoseRequest {
    std::int32_t animation = -1;
    double time = 0.0;
};

// Local transforms of every node for each request: locals[i * nodes + n] for request i, node n.
// Errors (locals untouched): Errc::size_mismatch when locals.size() != requests.size() * nodes,
// Errc::index_out_of_range for an animation index outside the model, Errc::zero_quaternion or
// Errc::non_finite when a sampled rotation cannot be normalised (a CUBICSPLINE through zero).
Status sampleLocals(const Model& model, std::span<const PoseRequest> requests, TimeMode mode,
                    std::span<VQMd> locals);
Status sampleLocals(const Model& model, std::span<const PoseRequest> requests, TimeMode mode,
                    std::span<VQM> locals);

// One layer of a blended pose: a clip (animation index; -1 the rest pose) at a time, with a
// weight (finite, >= 0).
struct PoseLayer {
    std::int32_t animation = -1;
    double time = 0.0;
    double weight = 1.0;
};

// Blended locals of `instances` instances: instance i samples every layer l at layers[l].time +
// i * timeStep (as sampleLocals, in double) and blends them with vqm::BlendingJob<double> (the
// nodes' rest transforms where every weight is 0) into locals[i * nodes + n]; the float overload
// rounds the double result once. Errors (locals untouched): BlendingJob's (1 to 4 layers, a
// weight negative or not finite: invalid_argument), sampleLocals' (an animation outside the
// model: index_out_of_range), size_mismatch when locals.size() != instances * nodes.
Status sampleBlendedLocals(const Model& model, std::span<const PoseLayer> layers,
                           std::size_t instances, double timeStep, TimeMode mode,
                           std::span<VQMd> locals);
Status sampleBlendedLocals(const Model& model, std::span<const PoseLayer> layers,
                           std::size_t instances, double timeStep, TimeMode mode,
                           std::span<VQM> locals);

// Samples `requests` into `locals` (as sampleLocals, same size rules) and hands the hierarchy job
// over them, with nodeModels as its output, to `runHierarchy` (a back end's run: the reference's
// job.run(), or gpu::run on a context). Errors: sampleLocals' (nothing written), else
// runHierarchy's Status. runHierarchyOf is the hand-over alone, for locals already sampled.
template <typename RunHierarchy>
Status runHierarchyOf(const Model& model, std::size_t instances, std::span<VQM> locals,
                      std::span<VQM> nodeModels, RunHierarchy&& runHierarchy) {
    const std::vector<std::int32_t> parents = model.parents();
    LocalToModelJob<float> job;
    job.parents = parents;
    job.instances = instances;
    job.locals = locals;
    job.models = nodeModels;
    return runHierarchy(job);
}
template <typename RunHierarchy>
Status poseNodesWith(const Model& model, std::span<const PoseRequest> requests, TimeMode mode,
                     std::span<VQM> locals, std::span<VQM> nodeModels,
                     RunHierarchy&& runHierarchy) {
    if (auto s = sampleLocals(model, requests, mode, locals); !s) return s;
    return runHierarchyOf(model, requests.size(), locals, nodeModels, runHierarchy);
}

// The same for blended layers: sampleBlendedLocals(model, layers, instances, timeStep, mode,
// locals), then the hierarchy job of `instances` instances handed to `runHierarchy`.
template <typename RunHierarchy>
Status poseLayersWith(const Model& model, std::span<const PoseLayer> layers, std::size_t instances,
                      double timeStep, TimeMode mode, std::span<VQM> locals,
                      std::span<VQM> nodeModels, RunHierarchy&& runHierarchy) {
    if (auto s = sampleBlendedLocals(model, layers, instances, timeStep, mode, locals); !s)
        return s;
    return runHierarchyOf(model, instances, locals, nodeModels, runHierarchy);
}

// The model-space transform of every node for one request, on the CPU (LocalToModelJob<double>).
struct NodePose {
    std::vector<VQMd> locals;  // per node
    std::vector<VQMd> models;  // per node: parents first composed with the local, roots = local
};
Result<NodePose> poseNodes(const Model& model, PoseRequest request, TimeMode mode);
// The same for the blend of `layers` (sampleBlendedLocals of one instance).
Result<NodePose> poseNodes(const Model& model, std::span<const PoseLayer> layers, TimeMode mode);

// Picks the joints of skin `skin` out of node transforms of `instances` instances
// (nodeModels[i * nodes + n]) into jointGlobals[i * joints + j]. Errors (jointGlobals
// untouched): size_mismatch, index_out_of_range (no such skin).
template <typename T>
Status gatherJointGlobals(const Model& model, std::int32_t skin,
                          std::span<const BasicVQM<T>> nodeModels, std::size_t instances,
                          std::span<BasicVQM<T>> jointGlobals);

// The joint matrix of glTF: toMatrix(global(joint)) * inverseBindMatrix(joint), in double.
// Needs a valid skin (checkSkin) and joint < its joint count; nothing is checked here.
Mat4<double> jointMatrix(const Model& model, std::int32_t skin, std::size_t joint,
                         const VQMd& jointGlobal);

// All skins and primitives: validates `skin` as an index of model.skins.
Status checkSkin(const Model& model, std::int32_t skin);

}  // namespace vqm::gltf
