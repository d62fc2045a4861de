// Generated LAS files for every version and point data record format, and a plain reading of
// a LAS file's bytes to check vqm's outputs against. Tests only.
#pragma once

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/glm.hpp>

namespace vqm::test {

struct LasSpec {
    unsigned minor = 2;       // LAS 1.minor
    unsigned format = 0;      // point data record format
    unsigned extraBytes = 0;  // beyond the format's minimum record length
    std::uint64_t points = 200;
    double scale[3] = {0.01, 0.01, 0.001};
    double offset[3] = {600000.0, 4000000.0, 0.0};
    std::int32_t range = 1000000;  // X Y Z integers in [-range, range]
    bool crs = true;               // a LASF_Projection GeoKeyDirectory VLR (and a WKT EVLR in 1.4)
    unsigned seed = 1;
};

inline unsigned lasMinRecord(unsigned format) {
    static const unsigned n[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
    return n[format];
}

template <typename T>
void putAt(std::string& s, std::size_t at, T v) {
    std::memcpy(s.data() + at, &v, sizeof v);
}
template <typename T>
T getAt(const std::string& s, std::size_t at) {
    T v;
    std::memcpy(&v, s.data() + at, sizeof v);
    return v;
}

inline std::string lasVlr(const char* user, std::uint16_t id, const std::string& payload,
                          bool extended) {
    std::string v(extended ? 60 : 54, '\0');
    std::memcpy(v.data() + 2, user, std::strlen(user));
    putAt<std::uint16_t>(v, 18, id);
    if (extended)
        putAt<std::uint64_t>(v, 20, payload.size());
    else
        putAt<std::uint16_t>(v, 20, static_cast<std::uint16_t>(payload.size()));
    std::memcpy(v.data() + (extended ? 28 : 22), "vqm test record", 15);
    return v + payload;
}

// A LAS file: random bytes in every field of every record (X Y Z in range), VLRs (a GeoTIFF
// key directory, a private one) and padding before the points, after them a waveform record
// (1.3) or two EVLRs (1.4), the header's bounds those of the points.
inline std::string makeLas(const LasSpec& s) {
    std::mt19937 rng(s.seed);
    auto byte = [&] { return static_cast<char>(rng() & 0xFF); };
    const std::size_t headerSize = s.minor >= 4 ? 375 : s.minor == 3 ? 235 : 227;
    std::string h(headerSize, '\0');
    std::memcpy(h.data(), "LASF", 4);
    putAt<std::uint16_t>(h, 4, 42);              // file source id
    putAt<std::uint16_t>(h, 6, 0x11);            // global encoding (GPS time, WKT bit)
    for (int i = 8; i < 24; ++i) h[i] = byte();  // GUID
    h[24] = 1;
    h[25] = static_cast<char>(s.minor);
    std::memcpy(h.data() + 26, "vqm test", 8);
    std::memcpy(h.data() + 58, "vqm test generator", 18);
    putAt<std::uint16_t>(h, 90, 346);
    putAt<std::uint16_t>(h, 92, 2026);
    putAt<std::uint16_t>(h, 94, static_cast<std::uint16_t>(headerSize));
    std::string vlrs;
    std::uint32_t nVlr = 0;
    if (s.crs) {
        std::string keys(16, '\0');  // GeoKeyDirectory: version 1.1.0, one key
        putAt<std::uint16_t>(keys, 0, 1);
        putAt<std::uint16_t>(keys, 2, 1);
        putAt<std::uint16_t>(keys, 6, 1);
        putAt<std::uint16_t>(keys, 8, 3072);  // ProjectedCSTypeGeoKey
        putAt<std::uint16_t>(keys, 12, 1);
        putAt<std::uint16_t>(keys, 14, 32633);  // UTM 33N
        vlrs += lasVlr("LASF_Projection", 34735, keys, false);
        ++nVlr;
    }
    vlrs += lasVlr("vqm", 7, "private", false);
    ++nVlr;
    vlrs += std::string("\xDD\xCC", 2);  // the 1.0 pad, bytes that are no VLR
    const std::uint32_t pointOffset = static_cast<std::uint32_t>(headerSize + vlrs.size());
    putAt<std::uint32_t>(h, 96, pointOffset);
    putAt<std::uint32_t>(h, 100, nVlr);
    h[104] = static_cast<char>(s.format);
    const unsigned rl = lasMinRecord(s.format) + s.extraBytes;
    putAt<std::uint16_t>(h, 105, static_cast<std::uint16_t>(rl));
    for (int k = 0; k < 3; ++k) {
        putAt<double>(h, 131 + 8 * k, s.scale[k]);
        putAt<double>(h, 155 + 8 * k, s.offset[k]);
    }
    std::string pts(s.points * rl, '\0');
    std::uniform_int_distribution<std::int32_t> coord(-s.range, s.range);
    std::int32_t lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX},
                 hi[3] = {INT32_MIN, INT32_MIN, INT32_MIN};
    for (std::uint64_t i = 0; i < s.points; ++i) {
        for (unsigned b = 12; b < rl; ++b) pts[i * rl + b] = byte();
        for (int k = 0; k < 3; ++k) {
            const std::int32_t c = coord(rng);
            putAt<std::int32_t>(pts, i * rl + 4 * k, c);
            lo[k] = std::min(lo[k], c);
            hi[k] = std::max(hi[k], c);
        }
    }
    for (int k = 0; k < 3; ++k) {
        putAt<double>(h, 179 + 16 * k, double(hi[k]) * s.scale[k] + s.offset[k]);
        putAt<double>(h, 187 + 16 * k, double(lo[k]) * s.scale[k] + s.offset[k]);
    }
    const bool legacy = s.format < 6;
    putAt<std::uint32_t>(h, 107, legacy ? static_cast<std::uint32_t>(s.points) : 0u);
    for (int r = 0; r < 5; ++r)
        putAt<std::uint32_t>(h, 111 + 4 * r,
                             legacy ? static_cast<std::uint32_t>(s.points >> (r + 1)) : 0u);
    const std::uint64_t pointsEnd = pointOffset + pts.size();
    std::string tail;
    const bool waves = s.format == 4 || s.format == 5 || s.format == 9 || s.format == 10;
    if (s.minor == 3) {
        tail = lasVlr("LASF_Spec", 65535, std::string(32, '\x5A'), true);
        putAt<std::uint64_t>(h, 227, waves ? pointsEnd : 0);
    } else if (s.minor >= 4) {
        if (waves) tail += lasVlr("LASF_Spec", 65535, std::string(40, '\x5A'), true);
        if (s.crs)
            tail += lasVlr("LASF_Projection", 2112, "PROJCS[\"WGS 84 / UTM zone 33N\"]", true);
        tail += lasVlr("vqm", 8, "an extended private record", true);
        putAt<std::uint64_t>(h, 227, waves ? pointsEnd : 0);
        putAt<std::uint64_t>(h, 235, pointsEnd);
        putAt<std::uint32_t>(h, 243, (waves ? 1u : 0u) + (s.crs ? 1u : 0u) + 1u);
        putAt<std::uint64_t>(h, 247, s.points);
        for (int r = 0; r < 15; ++r) putAt<std::uint64_t>(h, 255 + 8 * r, s.points >> (r + 1));
    }
    return h + vlrs + pts + tail;
}

// The valid (version, format) pairs: 1.2 formats 0-3, 1.3 0-5, 1.4 0-10.
inline std::vector<std::pair<unsigned, unsigned>> lasVersionsAndFormats() {
    std::vector<std::pair<unsigned, unsigned>> v;
    for (unsigned minor = 2; minor <= 4; ++minor)
        for (unsigned f = 0; f <= (minor == 2 ? 3u : minor == 3 ? 5u : 10u); ++f)
            v.emplace_back(minor, f);
    return v;
}

// A LAS file's points as its bytes say: integers, decoded coordinates, the rest of each record.
struct LasFile {
    std::uint32_t pointOffset = 0, recordLength = 0;
    std::uint64_t count = 0;
    double scale[3]{}, offset[3]{}, min[3]{}, max[3]{};
    std::vector<std::int32_t> ints;  // 3 per point
    std::vector<double> xyz;         // 3 per point
    std::vector<std::string> rest;   // bytes 12.. of each record
};
inline LasFile parseLas(const std::string& d) {
    LasFile f;
    if (d.size() < 227) return f;
    f.pointOffset = getAt<std::uint32_t>(d, 96);
    f.recordLength = getAt<std::uint16_t>(d, 105);
    f.count = getAt<std::uint32_t>(d, 107);
    if (d[25] >= 4 && getAt<std::uint64_t>(d, 247) != 0) f.count = getAt<std::uint64_t>(d, 247);
    for (int k = 0; k < 3; ++k) {
        f.scale[k] = getAt<double>(d, 131 + 8 * k);
        f.offset[k] = getAt<double>(d, 155 + 8 * k);
        f.max[k] = getAt<double>(d, 179 + 16 * k);
        f.min[k] = getAt<double>(d, 187 + 16 * k);
    }
    for (std::uint64_t i = 0; i < f.count; ++i) {
        const std::size_t at = f.pointOffset + i * f.recordLength;
        if (at + f.recordLength > d.size()) break;
        for (int k = 0; k < 3; ++k) {
            const auto c = getAt<std::int32_t>(d, at + 4 * k);
            f.ints.push_back(c);
            f.xyz.push_back(double(c) * f.scale[k] + f.offset[k]);
        }
        f.rest.push_back(d.substr(at + 12, f.recordLength - 12));
    }
    return f;
}

// Everything of `out` against `in` under m: coordinates within half the scale (plus the
// rounding of the decode and, where given, the engine's bound at r), every other record byte, the
// bytes before and after the points (but the offsets, bounds and counts), bounds those of the
// stored points.
inline void expectLasTransformed(const std::string& inBytes, const std::string& outBytes,
                                 const glm::dmat4& m, const std::string& what,
                                 const std::function<double(const glm::dvec3&)>& engineBound = {}) {
    const auto a = parseLas(inBytes), b = parseLas(outBytes);
    ASSERT_EQ(a.count, b.count) << what;
    ASSERT_EQ(b.rest.size(), b.count) << what;
    ASSERT_EQ(a.recordLength, b.recordLength) << what;
    ASSERT_EQ(outBytes.size(), inBytes.size()) << what;
    double worst = 0;
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (std::size_t i = 0; i < a.count; ++i) {
        const glm::dvec4 want = m * glm::dvec4(a.xyz[3 * i], a.xyz[3 * i + 1], a.xyz[3 * i + 2], 1);
        for (int k = 0; k < 3; ++k) {
            const double got = b.xyz[3 * i + k];
            const glm::dvec3 r(a.xyz[3 * i], a.xyz[3 * i + 1], a.xyz[3 * i + 2]);
            const double tol =
                0.5 * b.scale[k] + 4e-16 * std::abs(want[k]) + (engineBound ? engineBound(r) : 0.0);
            worst = std::max(worst, std::abs(got - want[k]) / tol);
            lo[k] = std::min(lo[k], got);
            hi[k] = std::max(hi[k], got);
        }
        if (a.rest[i] != b.rest[i]) {
            ADD_FAILURE() << what << ": record " << i << "'s attributes changed";
            break;
        }
    }
    EXPECT_LE(worst, 1.0) << what;
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(b.scale[k], a.scale[k]) << what;
        EXPECT_EQ(b.min[k], lo[k]) << what << " axis " << k;
        EXPECT_EQ(b.max[k], hi[k]) << what << " axis " << k;
    }
    // The header but offsets and bounds (155..227) and counts; VLRs, points' other bytes, tail.
    EXPECT_EQ(outBytes.substr(0, 107), inBytes.substr(0, 107)) << what;
    EXPECT_EQ(outBytes.substr(107, 48), inBytes.substr(107, 48)) << what << ": counts";
    EXPECT_EQ(outBytes.substr(227, a.pointOffset - 227), inBytes.substr(227, a.pointOffset - 227))
        << what << ": 1.3/1.4 header fields and VLRs";
    const std::size_t end = a.pointOffset + a.count * a.recordLength;
    EXPECT_EQ(outBytes.substr(end), inBytes.substr(end)) << what << ": EVLRs";
}

}  // namespace vqm::test
