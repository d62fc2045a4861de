// Blending animation layers into one pose, with the semantics of ozz-animation's BlendingJob:
// per instance up to kMaxBlendLayers layers, each a set of local transforms (one per node, e.g.
// a clip sampled at its own time) with a weight. Per node of an instance, with W the sum of its
// layers' weights:
//   W > 0:  v = sum w_l v_l / W;  M = sum w_l M_l / W (scale/shear averaged linearly);
//           q = normalize(sum w_l s_l q_l), s_l = -1 where q_l lies in the other hemisphere
//           from the q of the first layer with a non-zero weight (dot < 0), else +1;
//   W = 0:  the node's rest transform (every layer weighted out: the bind or rest pose).
// Layers whose weight is 0 contribute nothing. One layer of any positive weight reproduces its
// locals exactly (the division and normalisation round once in T). Nodes that a clip does not
// animate hold their rest transform in that layer's locals (the sampler does so), so they blend
// into the rest pose as any other node.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm {

inline constexpr std::size_t kMaxBlendLayers = 4;

// One layer: locals[i * nodes + n] of node n of instance i, and weights[i] of instance i.
template <typename T>
struct BlendLayer {
    std::span<const BasicVQM<T>> locals;  // nodes * instances
    std::span<const T> weights;           // instances: finite, >= 0
};

// Blends `layers` into output[i * nodes + n]. In place is not allowed.
//
// validate() fails, and run() writes nothing, when:
//   - there are more than kMaxBlendLayers layers, or none (invalid_argument);
//   - a layer's locals do not hold nodes * instances transforms, or its weights not instances
//     (size_mismatch; the message names the layer);
//   - a weight is negative, NaN or infinite (invalid_argument; names the layer and instance);
//   - rest does not hold nodes transforms, or output not nodes * instances (size_mismatch);
//   - output overlaps a layer's locals or weights, or rest (invalid_argument).
template <typename T>
struct BlendingJob {
    std::size_t nodes = 0;
    std::size_t instances = 1;
    std::span<const BlendLayer<T>> layers;
    std::span<const BasicVQM<T>> rest;  // nodes: the pose where every weight is 0
    std::span<BasicVQM<T>> output;      // nodes * instances

    Status validate() const;
    Status run() const;
};

extern template struct BlendingJob<float>;
extern template struct BlendingJob<double>;

}  // namespace vqm
