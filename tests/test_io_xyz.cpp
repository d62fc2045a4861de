// vqm_io's XYZ text and raw .f32/.f64 readers and writers in process: extra columns kept
// verbatim, NaN and infinities, comments and blank lines, batch boundaries, sizes that are not
// whole points, and the bad lines with their line numbers.
#include <fcntl.h>
#include <ftw.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/io/point_file.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_point_io_test_support.hpp"

namespace vqm::io {
namespace {

using test::readBytes;
using test::tempPath;
using test::writeBytes;

// Reads path in batches and writes every batch to out (in out's format), untransformed.
Result<std::uint64_t> copyFile(const std::string& in, const std::string& out, std::size_t batch,
                               bool textFloat = false) {
    const int ifd = ::open(in.c_str(), O_RDONLY);
    const int ofd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    struct Closer {
        int a, b;
        ~Closer() {
            ::close(a);
            ::close(b);
        }
    } closer{ifd, ofd};
    auto r = openPointReader(ifd, in, *specFromPath(in));
    if (!r) return r.error();
    auto layout = outputLayout((*r)->layout(), *specFromPath(out), std::nullopt, false);
    if (!layout) return layout.error();
    auto w = openPointWriter(ofd, out, *layout, (*r)->layout());
    if (!w) return w.error();
    if (auto s = (*w)->begin(); !s) return s.error();
    PointBatch b;
    std::uint64_t n = 0;
    while (true) {
        if (auto s = (*r)->read(b, batch); !s) return s.error();
        if (auto s = (*w)->write(b, textFloat); !s) return s.error();
        n += b.size();
        if (b.end) break;
    }
    if (auto s = (*r)->finish(); !s) return s.error();
    if (auto s = (*w)->finish(n); !s) return s.error();
    return n;
}

TEST(io_xyz, ExtraColumnsAreKeptVerbatim) {
    const std::string text =
        "# a comment\n"
        "1 2 3\n"
        "\n"
        "  -1.5\t2.25e3 +3 255 0 0\tlabel with spaces\r\n"
        "0.1 0.2 0.3    \n"
        "nan inf -inf x\n"
        "1e-320 -0 1.7976931348623157e308";  // no final newline
    writeBytes(tempPath("a.xyz"), text);
    for (std::size_t batch : {1u, 2u, 3u, 1000u}) {
        auto n = copyFile(tempPath("a.xyz"), tempPath("b.xyz"), batch);
        ASSERT_TRUE(n.ok()) << n.error().message;
        EXPECT_EQ(*n, 5u);
        EXPECT_EQ(readBytes(tempPath("b.xyz")),
                  "1 2 3\n"
                  "-1.5 2250 3 255 0 0\tlabel with spaces\n"
                  "0.1 0.2 0.3    \n"
                  "nan inf -inf x\n"
                  "1e-320 -0 1.7976931348623157e+308\n");
    }
    // Text written from float results: the shortest float text.
    writeBytes(tempPath("c.xyz"), "0.1 0.2 0.3\n");
    ASSERT_TRUE(copyFile(tempPath("c.xyz"), tempPath("d.xyz"), 10, true).ok());
    EXPECT_EQ(readBytes(tempPath("d.xyz")), "0.1 0.2 0.3\n");
}

TEST(io_xyz, BadLinesNameTheirLine) {
    struct Case {
        std::string text, message;
    };
    for (const Case& c : {Case{"1 2 3\n4 5\n", ": line 2: fewer than 3 numbers"},
                          Case{"\n# x\n1 2 abc\n", ": line 3: 'abc' is not a number"},
                          Case{"1,2,3\n", ": line 1: '1,2,3' is not a number"},
                          Case{"1 2 3e999\n", "'3e999' is not a number"},
                          Case{"1 2 --3\n", "'--3' is not a number"}}) {
        writeBytes(tempPath("bad.xyz"), c.text);
        auto n = copyFile(tempPath("bad.xyz"), tempPath("out.xyz"), 10);
        ASSERT_FALSE(n.ok()) << c.text;
        EXPECT_EQ(n.error().code, Errc::parse);
        EXPECT_NE(n.error().message.find(c.message), std::string::npos) << n.error().message;
    }
}

TEST(io_xyz, XyzExtraColumnsCannotGoToPly) {
    writeBytes(tempPath("e.xyz"), "1 2 3\n4 5 6 7\n");
    auto n = copyFile(tempPath("e.xyz"), tempPath("e.ply"), 10);
    ASSERT_FALSE(n.ok());
    EXPECT_EQ(n.error().code, Errc::unsupported);
    // Without extra columns it can: the count is written into the header at the end.
    writeBytes(tempPath("f.xyz"), "1 2 3\n4 5 6\n7 8 9.5\n");
    ASSERT_TRUE(copyFile(tempPath("f.xyz"), tempPath("f.ply"), 2).ok());
    const std::string ply = readBytes(tempPath("f.ply"));
    EXPECT_NE(ply.find("element vertex 3 "), std::string::npos);
    EXPECT_NE(ply.find("property double x\n"), std::string::npos);
    ASSERT_TRUE(copyFile(tempPath("f.ply"), tempPath("g.xyz"), 2).ok());
    EXPECT_EQ(readBytes(tempPath("g.xyz")), "1 2 3\n4 5 6\n7 8 9.5\n");
}

TEST(io_raw, F32AndF64RoundTrip) {
    std::vector<float> pts;
    for (int i = 0; i < 3 * 1001; ++i) pts.push_back(static_cast<float>(i) * 0.37f - 100.0f);
    pts[4] = NAN;
    writeBytes(tempPath("p.f32"),
               std::string(reinterpret_cast<const char*>(pts.data()), pts.size() * sizeof(float)));
    for (std::size_t batch : {1u, 7u, 1001u, 5000u}) {
        ASSERT_TRUE(copyFile(tempPath("p.f32"), tempPath("q.f64"), batch).ok());
        ASSERT_TRUE(copyFile(tempPath("q.f64"), tempPath("r.f32"), batch).ok());
        EXPECT_EQ(readBytes(tempPath("r.f32")), readBytes(tempPath("p.f32")));
        EXPECT_EQ(readBytes(tempPath("q.f64")).size(), pts.size() * 8);
    }
    // Through PLY (float x y z from .f32, double from .f64) and back.
    ASSERT_TRUE(copyFile(tempPath("p.f32"), tempPath("p.ply"), 100).ok());
    EXPECT_NE(readBytes(tempPath("p.ply")).find("property float x"), std::string::npos);
    ASSERT_TRUE(copyFile(tempPath("p.ply"), tempPath("s.f32"), 100).ok());
    EXPECT_EQ(readBytes(tempPath("s.f32")), readBytes(tempPath("p.f32")));
}

TEST(io_raw, SizesThatAreNotWholePointsAreRefused) {
    writeBytes(tempPath("t.f32"), std::string(12 * 5 + 4, '\0'));
    const int fd = ::open(tempPath("t.f32").c_str(), O_RDONLY);
    auto r = openPointReader(fd, "t.f32", *specFromName("f32"));
    ::close(fd);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("64 bytes, is not a multiple of 12"), std::string::npos)
        << r.error().message;
    writeBytes(tempPath("t.f64"), std::string(24 * 2 + 8, '\0'));
    const int fd2 = ::open(tempPath("t.f64").c_str(), O_RDONLY);
    auto r2 = openPointReader(fd2, "t.f64", *specFromName("f64"));
    ::close(fd2);
    ASSERT_FALSE(r2.ok());
    EXPECT_NE(r2.error().message.find("not a multiple of 24"), std::string::npos);
}

}  // namespace
}  // namespace vqm::io

namespace vqm::io {
namespace {

TEST(io_raw, F32ReadsAsFloatsOnRequest) {
    std::vector<float> pts{1.5f, -2.0f, 3.25f, NAN, 1e30f, -0.0f, 7.0f, 8.0f, 9.0f};
    writeBytes(tempPath("fast.f32"),
               std::string(reinterpret_cast<const char*>(pts.data()), pts.size() * 4));
    const int fd = ::open(tempPath("fast.f32").c_str(), O_RDONLY);
    auto r = openPointReader(fd, "fast.f32", *specFromName("f32"));
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE((*r)->readFloat());
    PointBatch b;
    ASSERT_TRUE((*r)->read(b, 2).ok());
    EXPECT_TRUE(b.xyz.empty());
    ASSERT_EQ(b.size(), 2u);
    EXPECT_EQ(std::memcmp(b.xyzFloat.data(), pts.data(), 24), 0);
    ASSERT_TRUE((*r)->read(b, 2).ok());
    EXPECT_EQ(b.size(), 1u);
    EXPECT_EQ(b.xyzFloat[2], 9.0f);
    // The .f32 writer takes such batches as they are; .f64 widens them.
    for (const char* out : {"fast_out.f32", "fast_out.f64"}) {
        const int ofd = ::open(tempPath(out).c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        auto layout = outputLayout((*r)->layout(), *specFromPath(out), std::nullopt, false);
        auto w = openPointWriter(ofd, out, *layout, (*r)->layout());
        ASSERT_TRUE(w.ok());
        ASSERT_TRUE((*w)->write(b, true).ok());
        ASSERT_TRUE((*w)->finish(1).ok());
        ::close(ofd);
    }
    EXPECT_EQ(readBytes(tempPath("fast_out.f32")),
              std::string(reinterpret_cast<const char*>(pts.data() + 6), 12));
    const std::string f64 = readBytes(tempPath("fast_out.f64"));
    ASSERT_EQ(f64.size(), 24u);
    double z;
    std::memcpy(&z, f64.data() + 16, 8);
    EXPECT_EQ(z, 9.0);
    ::close(fd);
    // .f64 has no float reading.
    writeBytes(tempPath("slow.f64"), std::string(24, '\0'));
    const int fd2 = ::open(tempPath("slow.f64").c_str(), O_RDONLY);
    auto r2 = openPointReader(fd2, "slow.f64", *specFromName("f64"));
    ASSERT_TRUE(r2.ok());
    EXPECT_FALSE((*r2)->readFloat());
    ::close(fd2);
}

}  // namespace
}  // namespace vqm::io

namespace vqm::io {
namespace {

TEST(io_xyz, LongExtrasEndABatchEarlySoThatMemoryStaysBounded) {
    // 70 lines of 1,000,000 extra characters: more than kMaxBatchExtraBytes (64 MiB) in all.
    std::string text;
    const std::string extra = " " + std::string(999'999, 'x');
    for (int i = 0; i < 70; ++i) text += std::to_string(i) + " 0 0" + extra + "\n";
    writeBytes(tempPath("long.xyz"), text);
    test::OpenedReader r(tempPath("long.xyz"), "xyz");
    ASSERT_TRUE(r.reader.ok()) << r.reader.error().message;
    PointBatch b;
    test::expectBatchEndsAtTheExtrasBound(**r.reader, 1'000'000, b);
    const std::size_t first = b.size();
    ASSERT_TRUE((*r.reader)->read(b, 1000).ok());
    EXPECT_TRUE(b.end);
    EXPECT_EQ(first + b.size(), 70u);
    EXPECT_EQ(b.xyz[0], static_cast<double>(first));
}

}  // namespace
}  // namespace vqm::io
