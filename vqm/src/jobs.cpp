#include "vqm/jobs.hpp"

#include <functional>
#include <optional>
#include <string>

namespace vqm {
namespace {

template <typename T>
Status checkPoints(const StridedPoints<T>& p, const char* name) {
    if (p.count == 0) return {};
    if (p.data == nullptr)
        return makeError(Errc::invalid_argument, std::string(name) + " has points but no data");
    if (p.stride < 3)
        return makeError(
            Errc::invalid_argument,
            std::string(name) + " stride " + std::to_string(p.stride) + " is below 3 elements");
    return {};
}

}  // namespace

template <typename T>
Status TransformPointsJob<T>::validate() const {
    if (auto s = checkPoints(input, "input"); !s) return s;
    if (auto s = checkPoints(output, "output"); !s) return s;
    if (auto s = checkPoints(normalsIn, "normal input"); !s) return s;
    if (auto s = checkPoints(normalsOut, "normal output"); !s) return s;
    if (output.count != input.count)
        return makeError(Errc::size_mismatch, "output holds " + std::to_string(output.count) +
                                                  " points, input " + std::to_string(input.count));
    if (normalsIn.count != normalsOut.count)
        return makeError(Errc::size_mismatch,
                         "normal output holds " + std::to_string(normalsOut.count) +
                             " normals, normal input " + std::to_string(normalsIn.count));
    if (normalsIn.count != 0 && normalsIn.count != input.count)
        return makeError(Errc::size_mismatch, "there are " + std::to_string(normalsIn.count) +
                                                  " normals for " + std::to_string(input.count) +
                                                  " points");
    if (overlaps(input, output) && !sameArray(input, output))
        return makeError(Errc::invalid_argument,
                         "input and output overlap without being the same array");
    if (overlaps(normalsIn, normalsOut) && !sameArray(normalsIn, normalsOut))
        return makeError(Errc::invalid_argument,
                         "normal input and output overlap without being the same array");
    if (overlaps(output, normalsOut))
        return makeError(Errc::invalid_argument, "point and normal outputs overlap");
    // run() writes every point before it reads the first normal, so a point output over the
    // normal input would feed transformed points into the normal pass. The reverse case is
    // refused too: only the in-place pairs above may share memory.
    if (overlaps(output, normalsIn))
        return makeError(Errc::invalid_argument, "point output overlaps the normal input");
    if (overlaps(normalsOut, input))
        return makeError(Errc::invalid_argument, "normal output overlaps the point input");
    if (normalsIn.count != 0) {
        if (auto N = normalMatrix(transform); !N) return N.error();
    }
    return {};
}

template <typename T>
Status TransformPointsJob<T>::run() const {
    if (auto s = validate(); !s) return s;
    for (std::size_t i = 0; i < input.count; ++i) {
        const T* p = input.data + i * input.stride;
        const Vec3<T> r = transformPoint(transform, Vec3<T>(p[0], p[1], p[2]));
        T* o = output.data + i * output.stride;
        o[0] = r.x;
        o[1] = r.y;
        o[2] = r.z;
    }
    if (normalsIn.count != 0) {
        const Mat3<T> N = normalMatrix(transform).value();
        for (std::size_t i = 0; i < normalsIn.count; ++i) {
            const T* p = normalsIn.data + i * normalsIn.stride;
            const Vec3<T> n = N * Vec3<T>(p[0], p[1], p[2]);
            const Vec3<T> u = n / glm::length(n);  // a zero normal stays NaN: no direction to keep
            T* o = normalsOut.data + i * normalsOut.stride;
            o[0] = u.x;
            o[1] = u.y;
            o[2] = u.z;
        }
    }
    return {};
}

namespace {

// run() follows the precomputed order and trusts it to list each parent before its children, so
// levels computed for another parent array (or edited since) could read a parent's model
// transform before it is written, or index outside the arrays. O(n), no allocation: every
// parent in range, depth[j] == depth[parent] + 1 (which rules out cycles, since depth would grow
// around one) and an order of joints in range sorted by depth.
Status checkLevels(std::span<const std::int32_t> parents, const HierarchyLevels& lv) {
    const std::size_t n = parents.size();
    if (lv.order.size() != n)
        return makeError(Errc::size_mismatch,
                         "precomputed levels order " + std::to_string(lv.order.size()) +
                             " joints, the parent array has " + std::to_string(n));
    for (std::size_t j = 0; j < n; ++j) {
        const std::int32_t p = parents[j];
        if (auto s = checkParent(j, p, n); !s) return s;
        const std::uint32_t want = p < 0 ? 0u : lv.depth[static_cast<std::size_t>(p)] + 1u;
        if (lv.depth[j] != want)
            return makeError(
                Errc::invalid_argument,
                "precomputed levels do not match the parent array at joint " + std::to_string(j));
    }
    std::uint32_t previous = 0;
    for (std::uint32_t j : lv.order) {
        if (j >= n || lv.depth[j] < previous)
            return makeError(Errc::invalid_argument, "precomputed levels order joint " +
                                                         std::to_string(j) + " out of place");
        previous = lv.depth[j];
    }
    return {};
}

}  // namespace

template <typename T>
Status LocalToModelJob<T>::validate() const {
    if (levels != nullptr && levels->jointCount() != parents.size())
        return makeError(Errc::size_mismatch,
                         "precomputed levels describe " + std::to_string(levels->jointCount()) +
                             " joints, the parent array has " + std::to_string(parents.size()));
    const std::size_t joints = parents.size();
    if (joints != 0 && instances > locals.size() / joints)
        return makeError(Errc::size_mismatch,
                         std::to_string(instances) + " instances of " + std::to_string(joints) +
                             " joints need more than the " + std::to_string(locals.size()) +
                             " local transforms given");
    if (locals.size() != instances * joints)
        return makeError(Errc::size_mismatch,
                         "locals hold " + std::to_string(locals.size()) + " transforms, " +
                             std::to_string(instances) + " instances of " + std::to_string(joints) +
                             " joints need " + std::to_string(instances * joints));
    if (models.size() != locals.size())
        return makeError(Errc::size_mismatch, "models hold " + std::to_string(models.size()) +
                                                  " transforms, locals " +
                                                  std::to_string(locals.size()));
    if (!locals.empty()) {
        const auto* l0 = locals.data();
        const auto* l1 = l0 + locals.size();
        const auto* m0 = models.data();
        const auto* m1 = m0 + models.size();
        if (std::less<const BasicVQM<T>*>{}(l0, m1) && std::less<const BasicVQM<T>*>{}(m0, l1))
            return makeError(Errc::invalid_argument, "locals and models overlap");
    }
    if (levels == nullptr) {
        auto analysed = analyzeHierarchy(parents);
        if (!analysed) return analysed.error();
    } else if (auto s = checkLevels(parents, *levels); !s) {
        return s;
    }
    return {};
}

template <typename T>
Status LocalToModelJob<T>::run() const {
    if (auto s = validate(); !s) return s;
    std::optional<HierarchyLevels> own;
    const HierarchyLevels* lv = levels;
    if (lv == nullptr) {
        own = analyzeHierarchy(parents).value();
        lv = &*own;
    }
    const std::size_t joints = parents.size();
    for (std::size_t i = 0; i < instances; ++i) {
        const BasicVQM<T>* local = locals.data() + i * joints;
        BasicVQM<T>* model = models.data() + i * joints;
        for (std::uint32_t j : lv->order) {
            const std::int32_t p = parents[j];
            model[j] = p < 0 ? local[j] : compose(model[p], local[j]);
        }
    }
    return {};
}

template struct TransformPointsJob<float>;
template struct TransformPointsJob<double>;
template struct LocalToModelJob<float>;
template struct LocalToModelJob<double>;

}  // namespace vqm
