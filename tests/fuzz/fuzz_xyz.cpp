// Fuzzes the XYZ text reader. Invariant: a file that parses, written as XYZ text (and as binary
// PLY when it has no further columns) and read back, gives the same points (NaN as NaN) and the
// same rest of each line.
#include "point_roundtrip.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vqm;
    using namespace vqm::fuzz;
    const io::FileSpec xyz{io::FileFormat::xyz, io::PlyEncoding::binary_little_endian, false};
    auto original = readInput(data, size, xyz);
    if (!original) return 0;
    const PointData& d = *original;

    auto file = writeAll(d, xyz);
    check(file != nullptr, "XYZ to XYZ refused");
    auto again = readAll(file->fd(), xyz);
    check(again.has_value(), "written XYZ text does not read back",
          file->contents().substr(0, 200));
    checkSameCoordinates(d.xyz, again->xyz, "x y z differ after an XYZ round trip");
    check(d.extra == again->extra && d.extraEnd == again->extraEnd,
          "the rest of a line differs after an XYZ round trip");

    bool columns = false;
    for (std::size_t i = 0; i < d.extraEnd.size() && !columns; ++i)
        columns = d.extraEnd[i] != (i == 0 ? 0 : d.extraEnd[i - 1]);
    if (!columns) {
        auto ply = writeAll(
            d, io::FileSpec{io::FileFormat::ply, io::PlyEncoding::binary_little_endian, true});
        check(ply != nullptr, "XYZ to PLY refused");
        auto back = readAll(ply->fd(), io::FileSpec{io::FileFormat::ply, {}, false});
        check(back.has_value(), "a PLY written from XYZ does not read back");
        checkSameCoordinates(d.xyz, back->xyz, "x y z differ after XYZ to PLY");
    }
    return 0;
}
