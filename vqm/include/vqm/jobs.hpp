// The job descriptions, and the CPU reference that runs them: the oracle that every GPU job and
// the native CPU path are tested against. Simple scalar loops on purpose; exactness over speed.
//
// A job is a plain struct in the style of ozz-animation: spans in, spans out, validate() then
// run(). Each job's inputs and outputs are declared here once, and every back end takes this same
// struct: job.run() (the reference), vqm::native::run(job, native::Options) (vqm/native.hpp) and
// vqm::gpu::run(context, job, options) (host/gpu). Back-end settings live in those small option
// structs, never in the job. A job owns nothing and allocates nothing in run() (except where a
// job says so); run() validates first and leaves the outputs untouched on failure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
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

// True when `a` and `b` describe the same array element for element: the same data and the same
// stride, so that point i of one is point i of the other (the in-place case the jobs allow).
// Counts are not compared: a count mismatch is a size error, which the jobs report on their own.
template <typename A, typename B>
bool sameArray(const StridedPoints<A>& a, const StridedPoints<B>& b) noexcept {
    return static_cast<const void*>(a.data) == static_cast<const void*>(b.data) &&
           a.stride == b.stride;
}

// True when the elements spanned by `a` and `b` (extent(), from the first x to the last z) share
// a byte. Empty views overlap nothing.
template <typename A, typename B>
bool overlaps(const StridedPoints<A>& a, const StridedPoints<B>& b) noexcept {
    if (a.count == 0 || b.count == 0) return false;
    // std::less gives a total order over unrelated pointers.
    const auto* a0 = reinterpret_cast<const unsigned char*>(a.data);
    const auto* b0 = reinterpret_cast<const unsigned char*>(b.data);
    const auto* a1 = a0 + a.extent() * sizeof(A);
    const auto* b1 = b0 + b.extent() * sizeof(B);
    return std::less<const unsigned char*>{}(a0, b1) && std::less<const unsigned char*>{}(b0, a1);
}

// Formula (1) over a batch: output[i] = transform(input[i]); normals (optional: leave both
// empty) by the inverse transpose, renormalised (MATH.md 3.10). Only x, y, z of each output
// record are written; the rest of a record (w of a vec4, other interleaved fields) is left as it
// was. Non-finite coordinates pass through as NaN/inf by IEEE arithmetic; a zero normal becomes
// NaN.
//
// validate() fails, and run() writes nothing, when:
//   - a view has points but no data, or a stride below 3 (invalid_argument);
//   - output.count != input.count, normalsOut.count != normalsIn.count, or normals are given
//     for another number of points than input.count (size_mismatch);
//   - input and output overlap without being sameArray() (in place is allowed), likewise the
//     normal input and output, or the point output overlaps either normal view, or the normal
//     output overlaps the point input (invalid_argument);
//   - normals are given and M is singular (singular_matrix).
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
// models[i * joints + j] = models[i * joints + parent(j)] * locals[i * joints + j], roots copied,
// with joints = parents.size(). Parents may come after their children. `levels` may point at
// analyzeHierarchy(parents) computed once; when null, validate() and run() compute it (run()
// then allocates it). Non-finite inputs are not refused: NaN and infinity pass through to the
// joint's subtree.
//
// validate() fails, and run() writes nothing, when:
//   - levels describe another joint count than parents.size(), locals.size() !=
//     instances * joints, or models.size() != locals.size() (size_mismatch);
//   - locals and models overlap (invalid_argument);
//   - a parent is outside [-1, joints) (index_out_of_range) or the parents form a cycle
//     (hierarchy_cycle);
//   - precomputed levels do not match the parents: depths inconsistent or an order not sorted by
//     depth (invalid_argument), checked in O(n), so levels of another hierarchy are refused
//     rather than trusted.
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
