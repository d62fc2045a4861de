// vqm_io's PCD reader and writer in process: milk.pcd (binary_compressed), the organised
// table_scene_mug_stereo_textured.pcd (640 x 480, 97,920 NaN points), bunny.pcd (v.5 ascii) and
// generated clouds of every field type, count and encoding (F4 and F8 coordinates, normals,
// 8-byte integers, padding, organised, NaN, v.5 headers) read, written in every encoding and read
// back value for value, headers kept line for line; python3 pcdcheck.py (an independent reader)
// agrees; every bad input is refused with one message.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/io/pcd.hpp"
#include "vqm/io/point_file.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_pcd_test_support.hpp"
#include "vqm_point_io_test_support.hpp"

namespace vqm::io {
namespace {

using test::PcdSpec;
using test::readBytes;
using test::tempPath;
using test::writeBytes;

const std::string kData = std::string(VQM_SOURCE_DIR) + "/tests/data/";
const std::string kPcdCheck = kData + "validate/pcdcheck.py";

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * 8) == 0;
}
std::size_t nanPoints(const PointBatch& b) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < b.size(); ++i)
        if (std::isnan(b.xyz[3 * i]) || std::isnan(b.xyz[3 * i + 1]) ||
            std::isnan(b.xyz[3 * i + 2]))
            ++n;
    return n;
}
// The header's text up to its DATA line.
std::string headerOf(const std::string& bytes) {
    return bytes.substr(0, bytes.find("DATA "));
}

// Every point of `path`, which must read and hold `points` points, and its layout.
void readSample(const std::string& path, std::size_t points, PointLayout& l, PointBatch& pts) {
    auto r = test::readAllPoints(path, &l);
    ASSERT_TRUE(r.ok()) << path << ": " << r.error().message;
    ASSERT_EQ(r->size(), points) << path;
    pts = std::move(*r);
}

TEST(io_pcd, MilkIsBinaryCompressed) {
    PointLayout l;
    PointBatch pts;
    ASSERT_NO_FATAL_FAILURE(readSample(kData + "milk.pcd", 13704, l, pts));
    EXPECT_EQ(l.pcdEncoding, PcdEncoding::binary_compressed);
    EXPECT_FALSE(l.normals);
    EXPECT_EQ(l.coordType, ScalarType::float32);
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        lo = std::min(lo, pts.xyz[3 * i]);
        hi = std::max(hi, pts.xyz[3 * i]);
    }
    EXPECT_NEAR(lo, -0.140083, 1e-6);  // as pcdcheck.py reads it
    EXPECT_NEAR(hi, 0.0138067, 1e-7);
    const auto& lines = l.pcd->headerLines;
    EXPECT_NE(std::find(lines.begin(), lines.end(), "VIEWPOINT 0 0 0 1 0 0 0"), lines.end());
}

TEST(io_pcd, TheOrganisedStereoScanKeepsItsShapeAndNaNPoints) {
    const std::string in = kData + "table_scene_mug_stereo_textured.pcd";
    PointLayout l;
    PointBatch pts;
    ASSERT_NO_FATAL_FAILURE(readSample(in, 307200, l, pts));
    EXPECT_EQ(l.pcd->width, 640u);
    EXPECT_EQ(l.pcd->height, 480u);
    EXPECT_EQ(nanPoints(pts), 97920u);
    EXPECT_EQ(pts.extra.size(), 4u * 307200u);  // rgba
    const std::string out = tempPath("table.pcd");
    auto w = test::copyPointFile(in, out);
    ASSERT_TRUE(w.ok()) << w.error().message;
    EXPECT_EQ(w->pcdEncoding, PcdEncoding::binary_compressed);
    const std::string bytes = readBytes(out);
    EXPECT_EQ(headerOf(bytes), headerOf(readBytes(in)));
    EXPECT_NE(bytes.find("DATA binary_compressed\n"), std::string::npos);
    auto back = test::readAllPoints(out);
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_TRUE(sameBits(back->xyz, pts.xyz));
    EXPECT_EQ(back->extra, pts.extra);
    const std::string check = test::runChecker(kPcdCheck, out);
    EXPECT_NE(check.find("width=640 height=480 points=307200 data=binary_compressed"),
              std::string::npos)
        << check;
    EXPECT_NE(check.find("finite points=209280 NaN/inf points=97920"), std::string::npos) << check;
}

TEST(io_pcd, TheV5AsciiBunnyReadsAndWritesInEveryEncoding) {
    const std::string in = kData + "bunny.pcd";
    PointLayout l;
    PointBatch pts;
    ASSERT_NO_FATAL_FAILURE(readSample(in, 397, l, pts));
    EXPECT_EQ(l.pcdEncoding, PcdEncoding::ascii);
    EXPECT_DOUBLE_EQ(pts.xyz[0], double(0.0054216f));
    for (const char* enc : {"pcd-ascii", "pcd-binary", "pcd-binary-compressed"}) {
        const std::string out = tempPath(std::string("bunny-") + enc + ".pcd");
        test::CopyHooks h;
        h.outSpec = *specFromName(enc);
        h.batchPoints = 50;
        ASSERT_TRUE(test::copyPointFile(in, out, h).ok()) << enc;
        auto back = test::readAllPoints(out);
        ASSERT_TRUE(back.ok()) << enc << ": " << back.error().message;
        EXPECT_EQ(back->xyz, pts.xyz) << enc;
        EXPECT_EQ(headerOf(readBytes(out)), headerOf(readBytes(in))) << enc;
        const std::string check = test::runChecker(kPcdCheck, out);
        EXPECT_NE(check.find("points=397"), std::string::npos) << check;
        EXPECT_NE(check.find("x: -0.093938 .. 0.059562"), std::string::npos) << check;
    }
}

TEST(io_pcd, GeneratedCloudsOfEveryFieldKindRoundTripInEveryEncoding) {
    for (const char* data : {"ascii", "binary"})
        for (bool doubles : {false, true})
            for (bool organised : {false, true}) {
                PcdSpec s;
                s.data = data;
                s.doubles = doubles;
                s.width = organised ? 16 : 77;
                s.height = organised ? 9 : 1;
                s.nanEvery = 5;
                s.version = !organised;  // a v.5 header on the organised ones
                const std::string what = std::string(data) + (doubles ? " F8" : " F4") +
                                         (organised ? " organised v.5" : "");
                const std::string in = tempPath("gen.pcd");
                const std::string bytes = test::makePcd(s);
                writeBytes(in, bytes);
                PointLayout l;
                auto pts = test::readAllPoints(in, &l);
                ASSERT_TRUE(pts.ok()) << what << ": " << pts.error().message;
                ASSERT_EQ(pts->size(), s.width * s.height) << what;
                EXPECT_TRUE(l.normals) << what;
                EXPECT_EQ(l.coordType, doubles ? ScalarType::float64 : ScalarType::float32);
                EXPECT_EQ(nanPoints(*pts), (pts->size() + 4) / 5) << what;
                // rgb 4, curvature 4, label 2, stamp 8, hist 20, _ 3, tag 1.
                EXPECT_EQ(pts->extra.size(), 42u * pts->size()) << what;
                for (const char* enc : {"pcd-ascii", "pcd-binary", "pcd-binary-compressed"}) {
                    const std::string out = tempPath("gen-out.pcd");
                    test::CopyHooks h;
                    h.outSpec = *specFromName(enc);
                    h.batchPoints = 13;
                    ASSERT_TRUE(test::copyPointFile(in, out, h).ok()) << what << " to " << enc;
                    const std::string o = readBytes(out);
                    EXPECT_EQ(headerOf(o), headerOf(bytes)) << what << " to " << enc;
                    PointLayout lo;
                    auto back = test::readAllPoints(out, &lo);
                    ASSERT_TRUE(back.ok()) << what << " to " << enc << ": " << back.error().message;
                    EXPECT_TRUE(sameBits(back->xyz, pts->xyz)) << what << " to " << enc;
                    EXPECT_TRUE(sameBits(back->normals, pts->normals)) << what << " to " << enc;
                    EXPECT_EQ(back->extra, pts->extra) << what << " to " << enc;
                    EXPECT_EQ(lo.pcd->width, s.width);
                    EXPECT_EQ(lo.pcd->height, s.height);
                    if (std::string(enc) == "pcd-binary" && std::string(data) == "binary") {
                        EXPECT_EQ(o, bytes) << what << ": binary to binary, bit for bit";
                    }
                    // The checker reads no 8-byte integers (stamp) in binary records.
                    if (std::string(enc) == "pcd-ascii") {
                        const std::string check = test::runChecker(kPcdCheck, out);
                        EXPECT_NE(check.find("NaN/inf points=" + std::to_string(nanPoints(*pts))),
                                  std::string::npos)
                            << check;
                    }
                }
            }
}

// Expects reading `bytes` as PCD to fail with a message containing `want`.
void expectRefused(const std::string& bytes, const std::string& want, const std::string& what) {
    test::expectReadRefused(tempPath("bad.pcd"), bytes, want, what);
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
}

TEST(io_pcd, BadInputsAreRefused) {
    PcdSpec s;
    const std::string bin = test::makePcd(s);
    s.data = "ascii";
    const std::string txt = test::makePcd(s);
    expectRefused(bin.substr(0, bin.find("DATA")), "has no DATA line", "no DATA");
    expectRefused(replaced(bin, "DATA binary", "DATA zip"), "is not ascii, binary", "DATA zip");
    expectRefused(replaced(bin, "POINTS 60", "POINTS 61"), "is not WIDTH x HEIGHT", "POINTS");
    expectRefused(replaced(bin, "SIZE 4 4 4 4", "SIZE 4 4 4"), "SIZE gives 12 values for 13",
                  "SIZE count");
    expectRefused(replaced(bin, "TYPE F F F U", "TYPE F F F Q"), "is not I, U or F", "TYPE");
    expectRefused(replaced(bin, "TYPE F F F U", "TYPE F F U U"), "field z must be TYPE F",
                  "z of type U");
    expectRefused(replaced(bin, "FIELDS x y z", "FIELDS x y w"), "has no field z", "no z");
    expectRefused(replaced(bin, "WIDTH 60", "HEIGHTS 60"), "unknown keyword", "keyword");
    expectRefused(replaced(bin, "WIDTH 60\n", "WIDTH 60\nWIDTH 60\n"), "WIDTH given twice",
                  "twice");
    expectRefused(bin.substr(0, bin.size() - 30), "60 points of 66 bytes do not fit",
                  "truncated binary");
    expectRefused(bin + "xx", "data after the last point", "binary too long");
    expectRefused(replaced(replaced(replaced(bin, "WIDTH 60", "WIDTH 1099511627776"), "HEIGHT 1",
                                    "HEIGHT 1099511627776"),
                           "POINTS 60", "POINTS 0"),
                  "more than 2^40 points", "WIDTH x HEIGHT wraps around");
    std::string counts = "COUNT 1 1 1";
    for (int f = 0; f < 10; ++f) counts += " 1000000";
    expectRefused(replaced(bin, "COUNT 1 1 1 1 1 1 1 1 1 1 5 3 1", counts), "more than 16 MiB",
                  "a 36 MB point");
    expectRefused(txt.substr(0, txt.rfind(" ", txt.size() - 12)), "the file ends inside point 59",
                  "truncated ascii");
    expectRefused(replaced(txt, "DATA ascii\n", "DATA ascii\nzz "), "is not a F4 value",
                  "ascii number");
    expectRefused(txt + "1 2 3\n", "data after the last point", "ascii too long");

    // binary_compressed: from a good one, written by vqm_io.
    const std::string in = tempPath("c-in.pcd"), good = tempPath("c.pcd");
    writeBytes(in, bin);
    test::CopyHooks h;
    h.outSpec = *specFromName("pcd-binary-compressed");
    ASSERT_TRUE(test::copyPointFile(in, good, h).ok());
    const std::string c = readBytes(good);
    const std::size_t at = c.find("DATA binary_compressed\n") + 23;
    std::uint32_t sizes[2];
    std::memcpy(sizes, c.data() + at, 8);
    expectRefused(c.substr(0, at + 4), "before the binary_compressed sizes", "no sizes");
    expectRefused(c.substr(0, c.size() - 10), "the file ends inside the compressed data",
                  "truncated LZF");
    std::string b = c;
    const std::uint32_t lie = sizes[1] + 100;
    std::memcpy(b.data() + at + 4, &lie, 4);
    expectRefused(b, "is not POINTS x the", "uncompressed size");
    b = c;
    const std::uint32_t huge = 0x7FFFFFFF;
    std::memcpy(b.data() + at, &huge, 4);
    expectRefused(b, "compressed bytes do not fit in the file", "compressed size");
    b = c;
    for (std::size_t i = at + 8 + 10; i < at + 8 + 40 && i < b.size(); ++i) b[i] = '\xFF';
    expectRefused(b, "does not decompress", "corrupt LZF");
    b = replaced(c, "POINTS 60", "POINTS 6000");
    b = replaced(b, "WIDTH 60", "WIDTH 6000");
    expectRefused(b, "is not POINTS x the", "points beyond the block");
}

}  // namespace
}  // namespace vqm::io
