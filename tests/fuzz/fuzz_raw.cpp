// Fuzzes the raw packed readers (.f32, .f64). The first byte picks the format and whether the
// float fast path (readFloat) is asked for; the rest is the file. Invariant: a file that parses
// has as many points as its size says, and written back in its own format gives the same bytes
// (the same values, NaN as NaN, through the double path).
#include <cstring>

#include "point_roundtrip.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vqm;
    using namespace vqm::fuzz;
    if (size == 0) return 0;
    const bool f64 = (data[0] & 1) != 0, floats = (data[0] & 2) != 0;
    const std::size_t pointSize = f64 ? 24 : 12;
    const io::FileSpec spec{f64 ? io::FileFormat::f64 : io::FileFormat::f32, {}, false};
    auto original = readInput(data + 1, size - 1, spec, floats);
    if ((size - 1) % pointSize != 0) {
        check(!original, "a raw file whose size is not a multiple of the point size parsed");
        return 0;
    }
    check(original.has_value(), "a raw file of whole points did not parse");
    check(original->points == (size - 1) / pointSize, "raw point count");
    auto file = writeAll(*original, spec);
    check(file != nullptr, "raw to raw refused");
    const std::string out = file->contents();
    check(out.size() == size - 1, "raw round trip changed the size");
    const bool exact = f64 || floats;  // float -> double -> float may quiet a signalling NaN
    if (exact) {
        check(std::memcmp(out.data(), data + 1, out.size()) == 0, "raw round trip changed bytes");
    } else {
        for (std::size_t i = 0; i + 4 <= out.size(); i += 4) {
            float a, b;
            std::memcpy(&a, data + 1 + i, 4);
            std::memcpy(&b, out.data() + i, 4);
            check(sameValue(a, b), "raw round trip changed a value");
        }
    }
    return 0;
}
