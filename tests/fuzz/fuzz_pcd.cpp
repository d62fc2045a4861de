// Fuzzes the PCD reader (host/io/src/pcd.cpp; DATA ascii, binary, binary_compressed by LZF).
// Invariant: a cloud that parses, written as PCD in each encoding and read back, gives the same
// header fields, points and normals (NaN as NaN) and the same values of every other field (bytes
// for binary and binary_compressed; values, NaN as NaN, through ascii).
#include <cstring>

#include "point_roundtrip.hpp"
#include "vqm/io/pcd.hpp"

namespace {

using namespace vqm;
using namespace vqm::fuzz;

// The extras of a cloud compared value by value (the fields beyond x y z and normals).
void compareExtras(const io::PcdInfo& info, bool normals, const PointData& a, const PointData& b) {
    check(a.extra.size() == b.extra.size() && a.extraEnd == b.extraEnd, "PCD extras size differs");
    std::size_t at = 0;
    while (at < a.extra.size()) {
        for (std::size_t f = 0; f < info.fields.size(); ++f) {
            const int fi = static_cast<int>(f);
            bool skip = fi == info.xyz[0] || fi == info.xyz[1] || fi == info.xyz[2];
            if (normals)
                skip = skip || fi == info.normal[0] || fi == info.normal[1] || fi == info.normal[2];
            if (skip) continue;
            const io::PcdField& field = info.fields[f];
            for (std::uint32_t k = 0; k < field.count; ++k, at += field.size) {
                check(at + field.size <= a.extra.size(), "PCD extras end inside a field");
                const unsigned char *x = a.extra.data() + at, *y = b.extra.data() + at;
                if (field.type == 'F' && field.size == 4) {
                    float u, v;
                    std::memcpy(&u, x, 4);
                    std::memcpy(&v, y, 4);
                    check(sameValue(u, v), "a PCD float field differs", field.name);
                } else if (field.type == 'F' && field.size == 8) {
                    double u, v;
                    std::memcpy(&u, x, 8);
                    std::memcpy(&v, y, 8);
                    check(sameValue(u, v), "a PCD double field differs", field.name);
                } else {
                    check(std::memcmp(x, y, field.size) == 0, "a PCD field differs", field.name);
                }
            }
        }
        if (info.recordSize == 0) break;
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const io::FileSpec pcd{io::FileFormat::pcd, {}, false};
    auto original = readInput(data, size, pcd);
    if (!original) return 0;
    const PointData& d = *original;
    check(d.layout.pcd != nullptr, "a PCD layout without PcdInfo");
    for (auto enc :
         {io::PcdEncoding::ascii, io::PcdEncoding::binary, io::PcdEncoding::binary_compressed}) {
        io::FileSpec out = pcd;
        out.encodingGiven = true;
        out.pcdEncoding = enc;
        auto file = writeAll(d, out);
        check(file != nullptr, "PCD to PCD refused");
        auto again = readAll(file->fd(), pcd);
        check(again.has_value(), "a written PCD does not read back",
              file->contents().substr(0, 300));
        check(again->layout.pcd->fields.size() == d.layout.pcd->fields.size(), "PCD fields differ");
        check(again->points == d.points, "PCD point count differs");
        checkSameCoordinates(d.xyz, again->xyz, "PCD x y z differ after a round trip");
        checkSameCoordinates(d.normals, again->normals, "PCD normals differ after a round trip");
        if (enc == io::PcdEncoding::ascii)
            compareExtras(*d.layout.pcd, d.layout.normals, d, *again);
        else
            check(again->extra == d.extra, "PCD extras differ after a binary round trip");
    }
    return 0;
}
