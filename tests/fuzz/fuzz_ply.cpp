// Fuzzes the PLY reader (ascii, binary_little_endian, binary_big_endian: the header picks the
// encoding). Invariant: a file that parses, written in each of the three encodings and read back,
// gives the same header (comments, elements, properties), the same points and normals and the same
// values of every other property and element, record by record (NaN as NaN).
#include <cstring>

#include "point_roundtrip.hpp"

namespace {

using namespace vqm;
using namespace vqm::fuzz;

// The value of the little-endian scalar at p (the canonical encoding of the extras).
double load(const unsigned char* p, io::ScalarType t) {
    switch (t) {
#define VQM_FUZZ_LOAD(E, T)            \
    case io::ScalarType::E: {          \
        T v;                           \
        std::memcpy(&v, p, sizeof v);  \
        return static_cast<double>(v); \
    }
        VQM_FUZZ_LOAD(int8, std::int8_t)
        VQM_FUZZ_LOAD(uint8, std::uint8_t)
        VQM_FUZZ_LOAD(int16, std::int16_t)
        VQM_FUZZ_LOAD(uint16, std::uint16_t)
        VQM_FUZZ_LOAD(int32, std::int32_t)
        VQM_FUZZ_LOAD(uint32, std::uint32_t)
        VQM_FUZZ_LOAD(float32, float)
        VQM_FUZZ_LOAD(float64, double)
#undef VQM_FUZZ_LOAD
    }
    fail("unknown scalar type");
}

// Compares `records` records of `props` (skipping those in `skip`) in the canonical encoding,
// walking both byte strings; fails on any difference or when either ends early or has bytes left.
void compareRecords(const std::vector<io::PlyProperty>& props, const std::vector<bool>& skip,
                    std::uint64_t records, const std::vector<unsigned char>& a,
                    const std::vector<unsigned char>& b, const char* what) {
    std::size_t i = 0;
    auto take = [&](io::ScalarType t) {
        const std::size_t n = io::scalarSize(t);
        check(i + n <= a.size() && i + n <= b.size(), what, "values end early");
        const double x = load(a.data() + i, t), y = load(b.data() + i, t);
        if (!sameValue(x, y))
            fail(what, "byte " + std::to_string(i) + ": " + std::to_string(x) + " vs " +
                           std::to_string(y));
        i += n;
        return x;
    };
    for (std::uint64_t r = 0; r < records; ++r)
        for (std::size_t p = 0; p < props.size(); ++p) {
            if (skip[p]) continue;
            double items = 1;
            if (props[p].list) items = take(props[p].countType);
            check(items >= 0, what, "a negative list count was accepted");
            for (double k = 0; k < items; ++k) take(props[p].type);
        }
    check(i == a.size() && i == b.size(), what, "values left after the last record");
}

void compareLayouts(const io::PointLayout& a, const io::PointLayout& b) {
    check(a.headerLines == b.headerLines, "comments differ after a round trip");
    check(a.elements.size() == b.elements.size(), "element count differs");
    check(a.vertexElement == b.vertexElement, "vertex element moved");
    check(a.normals == b.normals && a.coordType == b.coordType,
          "normals or coordinate type differ");
    for (std::size_t e = 0; e < a.elements.size(); ++e) {
        const auto &x = a.elements[e], &y = b.elements[e];
        check(x.name == y.name && x.count == y.count, "element differs", x.name + " vs " + y.name);
        check(x.properties.size() == y.properties.size(), "property count differs");
        for (std::size_t p = 0; p < x.properties.size(); ++p) {
            const auto &u = x.properties[p], &v = y.properties[p];
            check(u.name == v.name && u.type == v.type && u.list == v.list &&
                      (!u.list || u.countType == v.countType),
                  "property differs", u.name + " vs " + v.name);
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const io::FileSpec ply{io::FileFormat::ply, io::PlyEncoding::binary_little_endian, false};
    auto original = readInput(data, size, ply);
    if (!original) return 0;
    const PointData& d = *original;
    check(d.layout.format == io::FileFormat::ply, "format");

    const auto& vertex = d.layout.elements[d.layout.vertexElement];
    std::vector<bool> vertexSkip(vertex.properties.size(), false);
    for (int k = 0; k < 3; ++k) vertexSkip[d.layout.xyzIndex[k]] = true;
    if (d.layout.normals)
        for (int k = 0; k < 3; ++k) vertexSkip[d.layout.normalIndex[k]] = true;

    for (auto enc : {io::PlyEncoding::ascii, io::PlyEncoding::binary_little_endian,
                     io::PlyEncoding::binary_big_endian}) {
        auto file = writeAll(d, io::FileSpec{io::FileFormat::ply, enc, true});
        check(file != nullptr, "PLY to PLY refused");
        auto again = readAll(file->fd(), ply);
        check(again.has_value(), "a written PLY does not read back",
              file->contents().substr(0, 200));
        check(again->layout.encoding == enc, "encoding not kept");
        compareLayouts(d.layout, again->layout);
        check(again->points == d.points, "point count differs");
        checkSameCoordinates(d.xyz, again->xyz, "x y z differ after a round trip");
        checkSameCoordinates(d.normals, again->normals, "normals differ after a round trip");
        compareRecords(vertex.properties, vertexSkip, d.points, d.extra, again->extra,
                       "vertex properties differ after a round trip");
        for (std::size_t e = 0; e < d.records.size(); ++e) {
            if (e == d.layout.vertexElement) continue;
            const auto& el = d.layout.elements[e];
            compareRecords(el.properties, std::vector<bool>(el.properties.size(), false),
                           d.recordCounts[e], d.records[e], again->records[e],
                           "element records differ after a round trip");
        }
    }
    return 0;
}
