#include "vqm/blending.hpp"

#include <cmath>
#include <string>

namespace vqm {
namespace {

template <typename A, typename B>
bool overlapping(std::span<A> a, std::span<B> b) {
    if (a.empty() || b.empty()) return false;
    const auto* a0 = reinterpret_cast<const unsigned char*>(a.data());
    const auto* b0 = reinterpret_cast<const unsigned char*>(b.data());
    return a0 < b0 + b.size_bytes() && b0 < a0 + a.size_bytes();
}

Error layerError(Errc code, std::size_t layer, const std::string& what) {
    return makeError(code, "blend layer " + std::to_string(layer) + ": " + what);
}

}  // namespace

template <typename T>
Status BlendingJob<T>::validate() const {
    if (layers.empty() || layers.size() > kMaxBlendLayers)
        return makeError(Errc::invalid_argument,
                         std::to_string(layers.size()) + " blend layers; 1 to " +
                             std::to_string(kMaxBlendLayers) + " are allowed");
    std::size_t count = 0;
    if (__builtin_mul_overflow(nodes, instances, &count))
        return makeError(Errc::invalid_argument, "nodes times instances overflows");
    if (rest.size() != nodes)
        return makeError(Errc::size_mismatch, "the rest pose holds " + std::to_string(rest.size()) +
                                                  " transforms, expected " + std::to_string(nodes));
    if (output.size() != count)
        return makeError(Errc::size_mismatch, "the output holds " + std::to_string(output.size()) +
                                                  " transforms, expected " + std::to_string(count));
    if (overlapping(output, rest))
        return makeError(Errc::invalid_argument, "the output overlaps the rest pose");
    for (std::size_t l = 0; l < layers.size(); ++l) {
        const BlendLayer<T>& layer = layers[l];
        if (layer.locals.size() != count)
            return layerError(Errc::size_mismatch, l,
                              "locals hold " + std::to_string(layer.locals.size()) +
                                  " transforms, expected " + std::to_string(count));
        if (layer.weights.size() != instances)
            return layerError(Errc::size_mismatch, l,
                              "weights hold " + std::to_string(layer.weights.size()) +
                                  ", expected one per instance (" + std::to_string(instances) +
                                  ")");
        if (overlapping(output, layer.locals) || overlapping(output, layer.weights))
            return layerError(Errc::invalid_argument, l, "the output overlaps its inputs");
        for (std::size_t i = 0; i < instances; ++i)
            if (!std::isfinite(layer.weights[i]) || layer.weights[i] < T(0))
                return layerError(
                    Errc::invalid_argument, l,
                    "the weight of instance " + std::to_string(i) + " is negative or not finite");
    }
    return {};
}

template <typename T>
Status BlendingJob<T>::run() const {
    if (auto s = validate(); !s) return s;
    for (std::size_t i = 0; i < instances; ++i) {
        T total = T(0);
        std::size_t first = layers.size();
        for (std::size_t l = 0; l < layers.size(); ++l) {
            total += layers[l].weights[i];
            if (first == layers.size() && layers[l].weights[i] > T(0)) first = l;
        }
        for (std::size_t n = 0; n < nodes; ++n) {
            const std::size_t at = i * nodes + n;
            if (!(total > T(0))) {
                output[at] = rest[n];
                continue;
            }
            const Quat<T> pivot = layers[first].locals[at].q();
            Vec3<T> v(T(0));
            Quat<T> q(T(0), T(0), T(0), T(0));
            Mat3<T> M(T(0));
            for (const BlendLayer<T>& layer : layers) {
                const T w = layer.weights[i];
                if (w == T(0)) continue;
                const BasicVQM<T>& t = layer.locals[at];
                v += w * t.v();
                M += w * t.M();
                q = q + (glm::dot(t.q(), pivot) < T(0) ? -w : w) * t.q();
            }
            // Every term has a non-negative dot with the pivot and the pivot's own term is
            // positive, so q is not zero.
            output[at] = BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, v / total,
                                     glm::normalize(q), M / total);
        }
    }
    return {};
}

template struct BlendingJob<float>;
template struct BlendingJob<double>;

}  // namespace vqm
