// Fuzzes the LAS reader (host/io/src/las.cpp). Invariant: a file that parses, written as LAS and
// read back, gives the same points (within half a unit of the file's scale: X Y Z are int32
// counts of it), the same bytes of every record beyond X Y Z and the same bytes after the points;
// a coordinate it reads is finite (it could not be written back otherwise).
#include <cmath>

#include "point_roundtrip.hpp"
#include "vqm/io/las.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vqm;
    using namespace vqm::fuzz;
    const io::FileSpec las{io::FileFormat::las, {}, false};
    auto original = readInput(data, size, las);
    if (!original) return 0;
    const PointData& d = *original;
    check(d.layout.las != nullptr, "a LAS layout without LasInfo");
    auto file = writeAll(d, las);
    check(file != nullptr, "LAS to LAS refused");
    auto again = readAll(file->fd(), las);
    check(again.has_value(), "a written LAS does not read back");
    check(again->points == d.points && again->xyz.size() == d.xyz.size(), "LAS point count");
    const auto& info = *d.layout.las;
    for (std::size_t i = 0; i < d.xyz.size(); ++i) {
        const double a = d.xyz[i], b = again->xyz[i];
        check(std::isfinite(a), "a LAS coordinate read as inf or NaN");
        const double tol = std::abs(info.scale[i % 3]) * 0.5 + 1e-12 * std::abs(a);
        if (!sameValue(a, b) && !(std::abs(a - b) <= tol))
            fail("LAS coordinates differ after a round trip",
                 std::to_string(a) + " vs " + std::to_string(b));
    }
    check(again->records == d.records, "the bytes after the LAS points differ after a round trip");
    // Extras: every record byte after X Y Z, verbatim.
    check(again->extraEnd == d.extraEnd && again->extra == d.extra,
          "LAS record bytes differ after a round trip");
    return 0;
}
