// vqm_io's LAS reader and writer in process: generated files of every version (1.2, 1.3, 1.4)
// and point data record format (0 to 10, with extra bytes) and simple.las (LAS 1.2 format 3,
// near 640,000 m) round trip bit for bit; under a transform the stored coordinates are within
// half the scale of double matrices, every other record byte, VLR and EVLR is kept, the header's
// bounds and counts are right and the offset is re-chosen when the transform would overflow
// int32; python3 lascheck.py (an independent reader) agrees; LAZ and truncated or lying headers
// are refused with one message.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "vqm/io/las.hpp"
#include "vqm/io/point_file.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_las_test_support.hpp"
#include "vqm_point_io_test_support.hpp"

namespace vqm::io {
namespace {

using test::getAt;
using test::LasSpec;
using test::makeLas;
using test::parseLas;
using test::putAt;
using test::readBytes;
using test::tempPath;
using test::writeBytes;

const std::string kSimple = std::string(VQM_SOURCE_DIR) + "/tests/data/simple.las";
const std::string kLasCheck = std::string(VQM_SOURCE_DIR) + "/tests/data/validate/lascheck.py";

std::string describe(const LasSpec& s) {
    return "LAS 1." + std::to_string(s.minor) + " format " + std::to_string(s.format) + " +" +
           std::to_string(s.extraBytes) + " bytes";
}

// A rotation about (1,2,3) by 40 degrees, then a translation: the oracle in double.
glm::dmat4 oracle(glm::dvec3 t) {
    return glm::translate(glm::dmat4(1.0), t) *
           glm::rotate(glm::dmat4(1.0), glm::radians(40.0), glm::normalize(glm::dvec3(1, 2, 3)));
}

// The copy hooks of a transform by m, with the offset fitted as vqm transform fits it (the
// input header's box, transformed).
test::CopyHooks transformHooks(const glm::dmat4& m, const PointLayout* in) {
    test::CopyHooks h;
    h.batchPoints = 37;
    h.transform = [m](PointBatch& b) {
        for (std::size_t i = 0; i < b.size(); ++i) {
            const glm::dvec4 p =
                m * glm::dvec4(b.xyz[3 * i], b.xyz[3 * i + 1], b.xyz[3 * i + 2], 1);
            for (int k = 0; k < 3; ++k) b.xyz[3 * i + k] = p[k];
        }
    };
    h.prepare = [m, in](PointLayout& out) -> Status {
        const auto& bb = in->las->bounds;
        std::array<double, 3> lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
        for (int c = 0; c < 8; ++c) {
            const glm::dvec4 p =
                m * glm::dvec4(bb[(c & 1) ? 3 : 0], bb[(c & 2) ? 4 : 1], bb[(c & 4) ? 5 : 2], 1);
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], p[k]);
                hi[k] = std::max(hi[k], p[k]);
            }
        }
        return fitLasOffset(out, lo, hi);
    };
    return h;
}

// `bytes` written to `in` and copied to `out` under m, as vqm transform copies a LAS file (the
// hooks of transformHooks for in's own layout).
Result<PointLayout> transformLas(const std::string& bytes, const std::string& in,
                                 const std::string& out, const glm::dmat4& m) {
    writeBytes(in, bytes);
    PointLayout inLayout;
    if (auto r = test::readAllPoints(in, &inLayout); !r) return r.error();
    return test::copyPointFile(in, out, transformHooks(m, &inLayout));
}

TEST(io_las, EveryVersionAndFormatRoundTripsBitForBit) {
    for (const auto& [minor, format] : test::lasVersionsAndFormats())
        for (unsigned extra : {0u, 5u}) {
            LasSpec s;
            s.minor = minor;
            s.format = format;
            s.extraBytes = extra;
            s.seed = minor * 100 + format * 2 + extra;
            const std::string in = tempPath("gen.las"), out = tempPath("gen-out.las");
            const std::string bytes = makeLas(s);
            writeBytes(in, bytes);
            test::CopyHooks h;
            h.batchPoints = 33;  // batches that do not divide the count
            auto l = test::copyPointFile(in, out, h);
            ASSERT_TRUE(l.ok()) << describe(s) << ": " << l.error().message;
            EXPECT_FALSE(l->las->offsetChanged);
            EXPECT_EQ(readBytes(out), bytes) << describe(s);
            // What the reader gives: X Y Z decoded, the rest of each record verbatim.
            PointLayout layout;
            auto pts = test::readAllPoints(in, &layout);
            ASSERT_TRUE(pts.ok()) << pts.error().message;
            const auto f = parseLas(bytes);
            ASSERT_EQ(pts->size(), s.points);
            EXPECT_EQ(pts->xyz, f.xyz) << describe(s);
            std::string rest;
            for (const auto& r : f.rest) rest += r;
            EXPECT_EQ(std::string(pts->extra.begin(), pts->extra.end()), rest) << describe(s);
            EXPECT_EQ(layout.las->pointFormat, format);
            EXPECT_EQ(layout.las->versionMinor, minor);
            EXPECT_TRUE(layout.las->coordinateSystem) << describe(s);
        }
}

TEST(io_las, EveryVersionAndFormatUnderATransformMatchesDoubleMatrices) {
    const glm::dmat4 m = oracle({1234.5, -678.25, 42.0});
    for (const auto& [minor, format] : test::lasVersionsAndFormats()) {
        LasSpec s;
        s.minor = minor;
        s.format = format;
        s.extraBytes = 3;
        s.seed = 7 + minor * 20 + format;
        const std::string in = tempPath("t.las"), out = tempPath("t-out.las");
        const std::string bytes = makeLas(s);
        auto l = transformLas(bytes, in, out, m);
        ASSERT_TRUE(l.ok()) << describe(s) << ": " << l.error().message;
        EXPECT_FALSE(l->las->offsetChanged) << describe(s);
        test::expectLasTransformed(bytes, readBytes(out), m, describe(s));
        EXPECT_EQ(readBytes(out).substr(155, 24), bytes.substr(155, 24)) << "offsets kept";
    }
}

TEST(io_las, TheOffsetIsRechosenWhenTheTransformWouldOverflowInt32) {
    // Scale 0.01 holds +-21,474 km about the offset: 5e7 m away it must move.
    const glm::dmat4 m = oracle({5e7, -3e7, 0.0});
    LasSpec s;
    s.minor = 4;
    s.format = 6;
    const std::string in = tempPath("o.las"), out = tempPath("o-out.las");
    const std::string bytes = makeLas(s);
    auto l = transformLas(bytes, in, out, m);
    ASSERT_TRUE(l.ok()) << l.error().message;
    EXPECT_TRUE(l->las->offsetChanged);
    const std::string o = readBytes(out);
    const auto f = parseLas(o);
    EXPECT_NE(f.offset[0], 600000.0);
    EXPECT_NE(f.offset[1], 4000000.0);
    EXPECT_EQ(f.offset[0], l->las->offset[0]);
    test::expectLasTransformed(bytes, o, m, "offset re-chosen");
    // Without the new offset the writer refuses rather than wrap around.
    test::CopyHooks h = transformHooks(m, nullptr);
    h.prepare = nullptr;
    auto bad = test::copyPointFile(in, out, h);
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("does not fit LAS's int32"), std::string::npos)
        << bad.error().message;
}

TEST(io_las, ABoxWiderThanInt32TimesTheScaleIsRefused) {
    LasSpec s;
    const std::string in = tempPath("w.las");
    writeBytes(in, makeLas(s));
    PointLayout inLayout;
    ASSERT_TRUE(test::readAllPoints(in, &inLayout).ok());
    auto out = outputLayout(inLayout, *specFromName("las"), inLayout.count, false);
    ASSERT_TRUE(out.ok());
    const auto st = fitLasOffset(*out, {-3e7, 0, 0}, {3e7, 1, 1});  // 6e9 units of 0.01
    ASSERT_FALSE(st.ok());
    EXPECT_EQ(st.error().code, Errc::unsupported);
    EXPECT_NE(st.error().message.find("more than LAS's int32"), std::string::npos);
}

TEST(io_las, SimpleLasRoundTripsAndTransformsNear640km) {
    PointLayout layout;
    auto pts = test::readAllPoints(kSimple, &layout);
    ASSERT_TRUE(pts.ok()) << pts.error().message;
    ASSERT_EQ(pts->size(), 1065u);
    EXPECT_EQ(layout.las->pointFormat, 3u);
    EXPECT_EQ(layout.las->recordLength, 34u);
    EXPECT_EQ(layout.las->versionMinor, 2u);
    EXPECT_FALSE(layout.las->coordinateSystem);
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (std::size_t i = 0; i < pts->size(); ++i) {
        lo = std::min(lo, pts->xyz[3 * i]);
        hi = std::max(hi, pts->xyz[3 * i]);
    }
    EXPECT_NEAR(lo, 635619.85, 1e-6);
    EXPECT_NEAR(hi, 638982.55, 1e-6);
    const std::string out = tempPath("simple-id.las");
    ASSERT_TRUE(test::copyPointFile(kSimple, out).ok());
    EXPECT_EQ(readBytes(out), readBytes(kSimple));

    const glm::dmat4 m = oracle({-100.5, 250.25, 3.0});
    const std::string moved = tempPath("simple-moved.las");
    auto l = test::copyPointFile(kSimple, moved, transformHooks(m, &layout));
    ASSERT_TRUE(l.ok()) << l.error().message;
    test::expectLasTransformed(readBytes(kSimple), readBytes(moved), m, "simple.las");
    const std::string check = test::runChecker(kLasCheck, moved);
    EXPECT_NE(check.find("legacy_point_count=1065 by_return=(925, 114, 21, 5, 0)"),
              std::string::npos)
        << check;
    EXPECT_NE(check.find("points end at 36437, file size 36437 -> exact"), std::string::npos)
        << check;
    EXPECT_NE(check.find("decoded bbox matches header: True"), std::string::npos) << check;
}

TEST(io_las, TheIndependentCheckerReadsEveryGeneratedOutput) {
    const glm::dmat4 m = oracle({10, 20, 30});
    for (const auto& [minor, format] : test::lasVersionsAndFormats()) {
        LasSpec s;
        s.minor = minor;
        s.format = format;
        s.points = 50;
        const std::string in = tempPath("c.las"), out = tempPath("c-out.las");
        ASSERT_TRUE(transformLas(makeLas(s), in, out, m).ok());
        const std::string check = test::runChecker(kLasCheck, out);
        EXPECT_NE(check.find("LAS 1." + std::to_string(minor)), std::string::npos) << check;
        EXPECT_NE(check.find("point_format=" + std::to_string(format) + " "), std::string::npos)
            << check;
        // The checker decodes by the legacy count, which formats 6 to 10 leave at 0.
        if (format < 6) {
            EXPECT_NE(check.find("decoded bbox matches header: True"), std::string::npos) << check;
        }
        EXPECT_NE(check.find("VLR 0: user_id='LASF_Projection' record_id=34735"), std::string::npos)
            << check;
        if (minor == 4) {
            EXPECT_NE(check.find("LAS1.4 point count 50"), std::string::npos) << check;
        }
    }
}

// Expects opening (or reading) `bytes` as LAS to fail with a message containing `want`.
void expectRefused(const std::string& bytes, const std::string& want, const std::string& what) {
    test::expectReadRefused(tempPath("bad.las"), bytes, want, what);
}

TEST(io_las, LazIsRefusedByName) {
    LasSpec s;
    s.format = 3;
    std::string b = makeLas(s);
    b[104] = static_cast<char>(b[104] | 0x80);  // the LAZ compressed bit
    expectRefused(b, "LAZ (compressed LAS) is not supported", "compressed bit");
    auto spec = specFromPath("/tmp/scan.LAZ");
    ASSERT_FALSE(spec.ok());
    EXPECT_NE(spec.error().message.find("LAZ"), std::string::npos);
    // A laszip VLR without the bit.
    b = makeLas(s);
    std::memcpy(b.data() + 227 + 54 + 16 + 2, "laszip encoded\0", 15);  // the second VLR's user
    expectRefused(b, "LAZ", "laszip VLR");
}

// `bytes` with the value `v` written at byte `at` (a header field made to lie).
template <typename T>
std::string patched(std::string bytes, std::size_t at, T v) {
    putAt<T>(bytes, at, v);
    return bytes;
}

TEST(io_las, TruncatedAndLyingHeadersAreRefused) {
    LasSpec s;
    s.minor = 4;
    s.format = 7;
    const std::string good = makeLas(s);
    const auto f = parseLas(good);
    expectRefused(good.substr(0, 100), "ends inside the LAS header", "truncated header");
    expectRefused(good.substr(0, 300), "ends inside the LAS header", "truncated 1.4 header");
    expectRefused(good.substr(0, f.pointOffset - 10), "past the end of the file",
                  "truncated in the VLRs");
    expectRefused(good.substr(0, f.pointOffset + 5 * f.recordLength + 7), "point records of",
                  "truncated in the points");
    expectRefused("PLYX" + good.substr(4), "not a LAS file", "signature");
    expectRefused(patched<std::uint16_t>(good, 94, 227),
                  "header size 227 is smaller than LAS 1.4's 375", "header size");
    expectRefused(patched<std::uint32_t>(good, 96, static_cast<std::uint32_t>(good.size() + 100)),
                  "is past the end of the file", "offset to points");
    expectRefused(patched<std::uint32_t>(good, 96, 300), "is inside the 375-byte header",
                  "offset inside the header");
    expectRefused(patched<std::uint32_t>(patched<std::uint64_t>(good, 247, f.count * 1000), 107, 0),
                  "need", "count x length beyond the file");
    expectRefused(patched<std::uint32_t>(good, 107, 7), "disagree", "legacy and 64-bit counts");
    expectRefused(patched<std::uint16_t>(good, 105, 20), "shorter than format 7's 36 bytes",
                  "record length");
    expectRefused(patched<std::uint32_t>(good, 100, 5), "runs past the offset to point data",
                  "VLR count");
    expectRefused(patched<std::uint16_t>(good, 375 + 20, 60000),
                  "runs past the offset to point data", "VLR length");
    expectRefused(patched<std::uint32_t>(good, 243, 9), "EVLR 2 of 9 runs past the end of the file",
                  "EVLR count");
    expectRefused(patched<std::uint64_t>(good, 235, 12), "start of the first EVLR", "EVLR start");
    expectRefused(patched<std::uint8_t>(patched<std::uint8_t>(good, 104, 6), 25, 2),
                  "format 6 needs LAS 1.4", "format of another version");
    expectRefused(patched<double>(good, 131, 0.0), "zero or not finite", "scale 0");
    expectRefused(patched<double>(good, 139, 1e300),  // the y scale: 2^31 of it is no double
                  "times int32 overflows a double", "scale 1e300");
    expectRefused(patched<std::uint8_t>(good, 104, 11), "format 11 is not a LAS format",
                  "format 11");
}

}  // namespace
}  // namespace vqm::io
