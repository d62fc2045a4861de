#include "vqm/io/las_transform.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

namespace vqm::io {
namespace {

std::string number17(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

}  // namespace

Result<std::vector<std::string>> fitLasOutput(PointLayout& out, const LasInfo& in,
                                              const VQMd& transform) {
    const auto& b = in.bounds;
    std::array<double, 3> lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (int c = 0; c < 8; ++c) {
        const Vec3<double> p =
            transform * Vec3<double>(b[(c & 1) ? 3 : 0], b[(c & 2) ? 4 : 1], b[(c & 4) ? 5 : 2]);
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], p[k]);
            hi[k] = std::max(hi[k], p[k]);
        }
    }
    if (auto s = fitLasOffset(out, lo, hi); !s) return s.error();
    std::vector<std::string> notes;
    const LasInfo& li = *out.las;
    if (li.offsetChanged)
        notes.push_back("LAS offset changed to " + number17(li.offset[0]) + ", " +
                        number17(li.offset[1]) + ", " + number17(li.offset[2]) +
                        " (the transformed coordinates overflow int32 at the input's; "
                        "scale kept)");
    if (li.coordinateSystem && transform.toMatrix() != Mat4<double>(1.0))
        notes.push_back("the coordinate system record (" + li.coordinateSystemWhat +
                        ") is kept as it was: the transformed coordinates may no longer "
                        "match it");
    return notes;
}

}  // namespace vqm::io
