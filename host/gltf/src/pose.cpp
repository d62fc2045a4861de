#include "vqm/gltf/pose.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "vqm/blending.hpp"
#include "vqm/jobs.hpp"

namespace vqm::gltf {

double clipTime(const Animation& animation, double time, TimeMode mode) {
    const double start = animation.start, end = animation.end, length = end - start;
    if (!std::isfinite(time)) return start;
    if (mode == TimeMode::loop && length > 0.0) {
        double r = std::fmod(time - start, length);
        if (r < 0.0) r += length;
        return start + r;
    }
    return std::clamp(time, start, end);
}

namespace {

struct Trs {
    Vec3<double> t{0.0};
    Quat<double> r = quatWXYZ(1.0, 0.0, 0.0, 0.0);
    Vec3<double> s{1.0};
};

// Key value k (the middle element of a CUBICSPLINE key), component c.
double keyValue(const Sampler& s, std::size_t k, std::size_t which, std::uint32_t c) {
    const std::size_t perKey = s.interpolation == Interpolation::cubicSpline ? 3 : 1;
    return static_cast<double>(s.values[(k * perKey + which) * s.components + c]);
}

// Samples `s` at time t into out[0..components).
void sample(const Sampler& s, double t, double* out) {
    const std::size_t n = s.times.size();
    const std::size_t mid = s.interpolation == Interpolation::cubicSpline ? 1 : 0;
    const auto hold = [&](std::size_t k) {
        for (std::uint32_t c = 0; c < s.components; ++c) out[c] = keyValue(s, k, mid, c);
    };
    if (n == 1 || t <= s.times.front()) return hold(0);
    if (t >= s.times.back()) return hold(n - 1);
    // The key interval [k, k+1] that holds t: times[k] <= t < times[k+1].
    const auto it = std::upper_bound(s.times.begin(), s.times.end(), t,
                                     [](double a, float b) { return a < static_cast<double>(b); });
    const std::size_t k = static_cast<std::size_t>(it - s.times.begin()) - 1;
    const double t0 = s.times[k], t1 = s.times[k + 1], td = t1 - t0;
    const double u = (t - t0) / td;
    switch (s.interpolation) {
        case Interpolation::step:
            return hold(k);
        case Interpolation::linear:
            if (s.components == 4) {
                const Quat<double> a = quatWXYZ(keyValue(s, k, 0, 3), keyValue(s, k, 0, 0),
                                                keyValue(s, k, 0, 1), keyValue(s, k, 0, 2));
                const Quat<double> b = quatWXYZ(keyValue(s, k + 1, 0, 3), keyValue(s, k + 1, 0, 0),
                                                keyValue(s, k + 1, 0, 1), keyValue(s, k + 1, 0, 2));
                // glm::slerp negates b when dot(a, b) < 0: the shortest arc, as glTF requires.
                const Quat<double> q = glm::slerp(a, b, u);
                out[0] = q.x;
                out[1] = q.y;
                out[2] = q.z;
                out[3] = q.w;
                return;
            }
            for (std::uint32_t c = 0; c < s.components; ++c)
                out[c] = keyValue(s, k, 0, c) * (1.0 - u) + keyValue(s, k + 1, 0, c) * u;
            return;
        case Interpolation::cubicSpline: {
            // p(u) = (2u^3 - 3u^2 + 1) v_k + td (u^3 - 2u^2 + u) b_k + (-2u^3 + 3u^2) v_k+1
            //        + td (u^3 - u^2) a_k+1, with b_k the out-tangent of key k and a_k+1 the
            // in-tangent of key k+1 (glTF 2.0, Appendix C).
            const double u2 = u * u, u3 = u2 * u;
            const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
                         h11 = u3 - u2;
            for (std::uint32_t c = 0; c < s.components; ++c)
                out[c] = h00 * keyValue(s, k, 1, c) + td * h10 * keyValue(s, k, 2, c) +
                         h01 * keyValue(s, k + 1, 1, c) + td * h11 * keyValue(s, k + 1, 0, c);
            return;
        }
    }
}

// The TRS at clip time t of every node that a's channels animate, into trs (marked in touched),
// the parts no channel drives at the node's rest values.
void sampleChannels(const Model& model, const Animation& a, double t, std::vector<Trs>& trs,
                    std::vector<char>& touched) {
    for (const Channel& ch : a.channels) {
        const std::size_t n = static_cast<std::size_t>(ch.node);
        if (!touched[n]) {
            trs[n] = {model.nodes[n].translation, model.nodes[n].rotation, model.nodes[n].scale};
            touched[n] = 1;
        }
        double v[4];
        sample(a.samplers[static_cast<std::size_t>(ch.sampler)], t, v);
        switch (ch.path) {
            case Path::translation:
                trs[n].t = Vec3<double>(v[0], v[1], v[2]);
                break;
            case Path::scale:
                trs[n].s = Vec3<double>(v[0], v[1], v[2]);
                break;
            case Path::rotation:
                trs[n].r = quatWXYZ(v[3], v[0], v[1], v[2]);
                break;
        }
    }
}

template <typename T>
Status sampleLocalsT(const Model& model, std::span<const PoseRequest> requests, TimeMode mode,
                     std::span<BasicVQM<T>> locals) {
    const std::size_t nodes = model.nodes.size();
    if (locals.size() != requests.size() * nodes)
        return makeError(Errc::size_mismatch, "sampleLocals: " + std::to_string(locals.size()) +
                                                  " locals for " + std::to_string(requests.size()) +
                                                  " poses of " + std::to_string(nodes) + " nodes");
    for (const PoseRequest& r : requests)
        if (r.animation < -1 || r.animation >= static_cast<std::int32_t>(model.animations.size()))
            return makeError(Errc::index_out_of_range, "animation " + std::to_string(r.animation) +
                                                           " does not exist (the model has " +
                                                           std::to_string(model.animations.size()) +
                                                           ")");
    std::vector<BasicVQM<T>> rest(nodes);
    for (std::size_t n = 0; n < nodes; ++n) rest[n] = model.nodes[n].local.template cast<T>();
    std::vector<BasicVQM<T>> out(locals.size());
    std::vector<Trs> trs(nodes);
    std::vector<char> touched(nodes, 0);
    for (std::size_t i = 0; i < requests.size(); ++i) {
        std::copy(rest.begin(), rest.end(), out.begin() + static_cast<std::ptrdiff_t>(i * nodes));
        if (requests[i].animation < 0) continue;
        const Animation& a = model.animations[static_cast<std::size_t>(requests[i].animation)];
        const double t = clipTime(a, requests[i].time, mode);
        sampleChannels(model, a, t, trs, touched);
        for (const Channel& ch : a.channels) {
            const std::size_t n = static_cast<std::size_t>(ch.node);
            if (!touched[n]) continue;
            touched[n] = 0;
            auto local = VQMd::fromTRS(trs[n].t, trs[n].r, trs[n].s);
            if (!local)
                return makeError(local.error().code,
                                 "animation " + std::to_string(requests[i].animation) + " at " +
                                     std::to_string(t) + " s, node " + std::to_string(n) + ": " +
                                     local.error().message);
            out[i * nodes + n] = local->template cast<T>();
        }
    }
    std::copy(out.begin(), out.end(), locals.begin());
    return {};
}

}  // namespace

Status sampleLocals(const Model& model, std::span<const PoseRequest> requests, TimeMode mode,
                    std::span<VQMd> locals) {
    return sampleLocalsT<double>(model, requests, mode, locals);
}

Status sampleLocals(const Model& model, std::span<const PoseRequest> requests, TimeMode mode,
                    std::span<VQM> locals) {
    return sampleLocalsT<float>(model, requests, mode, locals);
}

Status sampleBlendedLocals(const Model& model, std::span<const PoseLayer> layers,
                           std::size_t instances, double timeStep, TimeMode mode,
                           std::span<VQMd> locals) {
    const std::size_t nodes = model.nodes.size();
    if (locals.size() != instances * nodes)
        return makeError(Errc::size_mismatch,
                         "sampleBlendedLocals: " + std::to_string(locals.size()) + " locals for " +
                             std::to_string(instances) + " poses of " + std::to_string(nodes) +
                             " nodes");
    std::vector<std::vector<VQMd>> sampled(layers.size(), std::vector<VQMd>(locals.size()));
    std::vector<std::vector<double>> weights(layers.size(), std::vector<double>(instances, 0.0));
    std::vector<BlendLayer<double>> views;
    std::vector<PoseRequest> requests(instances);
    for (std::size_t l = 0; l < layers.size(); ++l) {
        std::fill(weights[l].begin(), weights[l].end(), layers[l].weight);
        views.push_back({sampled[l], weights[l]});
    }
    std::vector<VQMd> rest(nodes);
    // As sampleLocals holds an unanimated node (cast: q renormalised in double, bit for bit).
    for (std::size_t n = 0; n < nodes; ++n) rest[n] = model.nodes[n].local.cast<double>();
    std::vector<VQMd> out(locals.size());
    BlendingJob<double> job;
    job.nodes = nodes;
    job.instances = instances;
    job.layers = views;
    job.rest = rest;
    job.output = out;
    if (auto s = job.validate(); !s) return s;  // before sampling: the weights and the count
    for (std::size_t l = 0; l < layers.size(); ++l) {
        for (std::size_t i = 0; i < instances; ++i)
            requests[i] = {layers[l].animation, layers[l].time + double(i) * timeStep};
        if (auto s = sampleLocals(model, requests, mode, std::span<VQMd>(sampled[l])); !s)
            return makeError(s.error().code,
                             "blend layer " + std::to_string(l) + ": " + s.error().message);
    }
    if (auto s = job.run(); !s) return s;
    std::copy(out.begin(), out.end(), locals.begin());
    return {};
}

Status sampleBlendedLocals(const Model& model, std::span<const PoseLayer> layers,
                           std::size_t instances, double timeStep, TimeMode mode,
                           std::span<VQM> locals) {
    if (locals.size() != instances * model.nodes.size())
        return makeError(Errc::size_mismatch,
                         "sampleBlendedLocals: " + std::to_string(locals.size()) + " locals for " +
                             std::to_string(instances) + " poses");
    std::vector<VQMd> blended(locals.size());
    if (auto s = sampleBlendedLocals(model, layers, instances, timeStep, mode, blended); !s)
        return s;
    for (std::size_t e = 0; e < blended.size(); ++e) locals[e] = blended[e].cast<float>();
    return {};
}

namespace {

// Every node's model transform from `pose.locals` (one instance), by the double reference.
Status poseFromLocals(const Model& model, NodePose& pose) {
    const std::vector<std::int32_t> parents = model.parents();
    LocalToModelJob<double> job;
    job.parents = parents;
    job.locals = pose.locals;
    job.models = pose.models;
    return job.run();
}

}  // namespace

Result<NodePose> poseNodes(const Model& model, std::span<const PoseLayer> layers, TimeMode mode) {
    NodePose pose;
    pose.locals.resize(model.nodes.size());
    pose.models.resize(model.nodes.size());
    if (auto s = sampleBlendedLocals(model, layers, 1, 0.0, mode, std::span<VQMd>(pose.locals)); !s)
        return s.error();
    if (auto s = poseFromLocals(model, pose); !s) return s.error();
    return pose;
}

Result<NodePose> poseNodes(const Model& model, PoseRequest request, TimeMode mode) {
    NodePose pose;
    pose.locals.resize(model.nodes.size());
    pose.models.resize(model.nodes.size());
    if (auto s = sampleLocals(model, std::span<const PoseRequest>(&request, 1), mode,
                              std::span<VQMd>(pose.locals));
        !s)
        return s.error();
    if (auto s = poseFromLocals(model, pose); !s) return s.error();
    return pose;
}

Status checkSkin(const Model& model, std::int32_t skin) {
    if (skin < 0 || static_cast<std::size_t>(skin) >= model.skins.size())
        return makeError(Errc::index_out_of_range, "skin " + std::to_string(skin) +
                                                       " does not exist (the model has " +
                                                       std::to_string(model.skins.size()) + ")");
    return {};
}

template <typename T>
Status gatherJointGlobals(const Model& model, std::int32_t skin,
                          std::span<const BasicVQM<T>> nodeModels, std::size_t instances,
                          std::span<BasicVQM<T>> jointGlobals) {
    if (auto s = checkSkin(model, skin); !s) return s;
    const Skin& k = model.skins[static_cast<std::size_t>(skin)];
    const std::size_t nodes = model.nodes.size(), joints = k.joints.size();
    if (nodeModels.size() != instances * nodes || jointGlobals.size() != instances * joints)
        return makeError(Errc::size_mismatch, "gatherJointGlobals: sizes do not match " +
                                                  std::to_string(instances) + " instances");
    for (std::size_t i = 0; i < instances; ++i)
        for (std::size_t j = 0; j < joints; ++j)
            jointGlobals[i * joints + j] =
                nodeModels[i * nodes + static_cast<std::size_t>(k.joints[j])];
    return {};
}

template Status gatherJointGlobals<float>(const Model&, std::int32_t, std::span<const VQM>,
                                          std::size_t, std::span<VQM>);
template Status gatherJointGlobals<double>(const Model&, std::int32_t, std::span<const VQMd>,
                                           std::size_t, std::span<VQMd>);

Mat4<double> jointMatrix(const Model& model, std::int32_t skin, std::size_t joint,
                         const VQMd& jointGlobal) {
    return jointGlobal.toMatrix() *
           model.skins[static_cast<std::size_t>(skin)].inverseBindMatrices[joint];
}

}  // namespace vqm::gltf
