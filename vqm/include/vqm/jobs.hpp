// The CPU reference jobs: the oracle that every GPU job and the native CPU path are tested
// against. Simple scalar loops on purpose; exactness over speed.
//
// A job is a plain struct in the style of ozz-animation: spans in, spans out, validate() then
// run(). It owns nothing and allocates nothing in run(); run() validates first and leaves the
// outputs untouched on failure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "vqm/hierarchy.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm {

// `count` points whose x, y, z are data[i * stride + 0..2] (stride in elements of T, >= 3):
// stride 3 is packed x,y,z; stride 4 a padded vec4; larger strides interleaved records.
template <typename T>
struct StridedPoints {
    T* data = nullptr;
    std::size_t count = 0;
    std::size_t stride = 3;

    bool empty() const { return count == 0; }
    // Elements spanned, from the first x to the last z.
    std::size_t extent() const { return count == 0 ? 0 : (count - 1) * stride + 3; }
};

template <typename T>
StridedPoints<const T> packed(std::span<const T> xyz) {
    return {xyz.data(), xyz.size() / 3, 3};
}
template <typename T>
StridedPoints<T> packed(std::span<T> xyz) {
    return {xyz.data(), xyz.size() / 3, 3};
}

// Formula (1) over a batch: output[i] = transform(input[i]); normals (optional: leave both
// empty) by the inverse transpose, renormalised (MATH.md 3.10). input and output may be the same
// array (same data and stride, in place); any other overlap is refused. Non-finite coordinates
// pass through as NaN/inf by IEEE arithmetic; a zero normal becomes NaN.
template <typename T>
struct TransformPointsJob {
    BasicVQM<T> transform;
    StridedPoints<const T> input;
    StridedPoints<T> output;
    StridedPoints<const T> normalsIn;
    StridedPoints<T> normalsOut;

    Status validate() const;
    Status run() const;
};

// Local to model space for `instances` copies of one hierarchy: for every instance i and joint j,
// models[i * joints + j] = models[i * joints + parent(j)] * locals[i * joints + j], roots copied.
// `levels` may point at analyzeHierarchy(parents) computed once; when null, validate() and run()
// compute it. Precomputed levels are checked against `parents` in O(n) (parents in range, depths
// consistent, order sorted by depth), so levels of another hierarchy are refused rather than
// trusted. locals and models must not overlap.
template <typename T>
struct LocalToModelJob {
    std::span<const std::int32_t> parents;
    const HierarchyLevels* levels = nullptr;
    std::size_t instances = 1;
    std::span<const BasicVQM<T>> locals;
    std::span<BasicVQM<T>> models;

    Status validate() const;
    Status run() const;
};

extern template struct TransformPointsJob<float>;
extern template struct TransformPointsJob<double>;
extern template struct LocalToModelJob<float>;
extern template struct LocalToModelJob<double>;

}  // namespace vqm
