// vqm_io's PLY reader and writer in process: the Stanford bunny (tests/data/bun_zipper.ply) and
// generated files (double x y z, normals, colours, lists, an element before the vertices) read,
// written in every encoding and read back value for value; every bad input with its message.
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

void writeText(const std::string& path, const std::string& text) {
    writeBytes(path, text);
}

const std::string kBunny = std::string(VQM_SOURCE_DIR) + "/tests/data/bun_zipper.ply";

// Everything a file holds, as the reader gives it.
struct Contents {
    PointLayout layout;
    PointBatch points;                                 // all of them, in one batch
    std::vector<std::vector<unsigned char>> elements;  // the records of every other element
};

Result<Contents> load(const std::string& path, std::size_t batch = 1000) {
    const int fd = ::open(path.c_str(), O_RDONLY);
    if (fd < 0) return makeError(Errc::io, "open " + path);
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    auto spec = specFromPath(path);
    if (!spec) return spec.error();
    auto r = openPointReader(fd, path, *spec);
    if (!r) return r.error();
    Contents c;
    c.layout = (*r)->layout();
    c.elements.resize(c.layout.elements.size());
    for (std::size_t e = 0; e < c.layout.elements.size(); ++e) {
        if (e == c.layout.vertexElement) {
            PointBatch b;
            while (true) {
                if (auto s = (*r)->read(b, batch); !s) return s.error();
                const std::size_t base = c.points.extra.size();
                c.points.xyz.insert(c.points.xyz.end(), b.xyz.begin(), b.xyz.end());
                c.points.normals.insert(c.points.normals.end(), b.normals.begin(), b.normals.end());
                c.points.extra.insert(c.points.extra.end(), b.extra.begin(), b.extra.end());
                for (auto end : b.extraEnd) c.points.extraEnd.push_back(base + end);
                if (b.end) break;
            }
            continue;
        }
        while (true) {
            std::size_t got = 0;
            if (auto s = (*r)->readRecords(e, c.elements[e], 777, got); !s) return s.error();
            if (got == 0) break;
        }
    }
    if (auto s = (*r)->finish(); !s) return s.error();
    return c;
}

// Writes c to path in the format that its extension (or `spec`) says.
Status save(const Contents& c, const std::string& path, FileSpec spec, std::size_t batch = 999) {
    auto layout = outputLayout(c.layout, spec, std::nullopt, false);
    if (!layout) return layout.error();
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return makeError(Errc::io, "open " + path);
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    auto w = openPointWriter(fd, path, *layout, c.layout);
    if (!w) return w.error();
    if (auto s = (*w)->begin(); !s) return s;
    for (std::size_t e = 0; e < c.layout.elements.size(); ++e) {
        if (e != c.layout.vertexElement) {
            if (auto s = (*w)->writeRecords(e, c.elements[e], c.layout.elements[e].count); !s)
                return s;
            continue;
        }
        const std::size_t n = c.points.size();
        for (std::size_t i = 0; i < n; i += batch) {
            const std::size_t k = std::min(batch, n - i);
            PointBatch b;
            b.xyz.assign(c.points.xyz.begin() + 3 * i, c.points.xyz.begin() + 3 * (i + k));
            if (!c.points.normals.empty())
                b.normals.assign(c.points.normals.begin() + 3 * i,
                                 c.points.normals.begin() + 3 * (i + k));
            if (!c.points.extraEnd.empty()) {
                const std::size_t from = i == 0 ? 0 : c.points.extraEnd[i - 1];
                b.extra.assign(c.points.extra.begin() + from,
                               c.points.extra.begin() + c.points.extraEnd[i + k - 1]);
                for (std::size_t j = 0; j < k; ++j)
                    b.extraEnd.push_back(c.points.extraEnd[i + j] - from);
            }
            if (auto s = (*w)->write(b, false); !s) return s;
        }
    }
    return (*w)->finish(c.points.size());
}

void expectSameValues(const Contents& a, const Contents& b) {
    ASSERT_EQ(a.points.size(), b.points.size());
    for (std::size_t i = 0; i < a.points.xyz.size(); ++i)
        ASSERT_EQ(a.points.xyz[i], b.points.xyz[i]) << i;
    EXPECT_EQ(a.points.normals, b.points.normals);
    EXPECT_EQ(a.points.extra, b.points.extra);
    EXPECT_EQ(a.points.extraEnd, b.points.extraEnd);
    ASSERT_EQ(a.elements.size(), b.elements.size());
    for (std::size_t e = 0; e < a.elements.size(); ++e)
        EXPECT_EQ(a.elements[e], b.elements[e]) << e;
    EXPECT_EQ(a.layout.headerLines, b.layout.headerLines);
    ASSERT_EQ(a.layout.elements.size(), b.layout.elements.size());
    for (std::size_t e = 0; e < a.layout.elements.size(); ++e) {
        EXPECT_EQ(a.layout.elements[e].name, b.layout.elements[e].name);
        EXPECT_EQ(a.layout.elements[e].count, b.layout.elements[e].count);
        ASSERT_EQ(a.layout.elements[e].properties.size(), b.layout.elements[e].properties.size());
        for (std::size_t p = 0; p < a.layout.elements[e].properties.size(); ++p) {
            const auto &x = a.layout.elements[e].properties[p],
                       &y = b.layout.elements[e].properties[p];
            EXPECT_EQ(x.name, y.name);
            EXPECT_EQ(x.type, y.type);
            EXPECT_EQ(x.list, y.list);
        }
    }
}

FileSpec ply(PlyEncoding e) {
    return FileSpec{FileFormat::ply, e, true};
}

TEST(io_ply, ReadsTheBunny) {
    auto c = load(kBunny);
    ASSERT_TRUE(c.ok()) << c.error().message;
    const PointLayout& l = c->layout;
    EXPECT_EQ(l.encoding, PlyEncoding::ascii);
    EXPECT_EQ(l.coordType, ScalarType::float32);
    EXPECT_FALSE(l.normals);
    ASSERT_EQ(l.elements.size(), 2u);
    EXPECT_EQ(l.elements[1].name, "face");
    EXPECT_EQ(l.elements[1].count, 69451u);
    EXPECT_EQ(c->points.size(), 35947u);
    EXPECT_EQ(l.headerLines, std::vector<std::string>{"comment zipper output"});
    EXPECT_TRUE(l.vertexExtras());
    EXPECT_TRUE(l.otherElements());
    // The bounding box of MANIFEST.md, and the first vertex as the file spells it.
    double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
    for (std::size_t i = 0; i < c->points.xyz.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], c->points.xyz[i]);
        hi[i % 3] = std::max(hi[i % 3], c->points.xyz[i]);
    }
    EXPECT_EQ(static_cast<float>(lo[0]), -0.0946899f);
    EXPECT_EQ(static_cast<float>(hi[1]), 0.187321f);
    EXPECT_EQ(static_cast<float>(c->points.xyz[0]), -0.0378297f);
    // Extras: confidence and intensity as float bytes; faces: uchar 3 then 3 ints.
    ASSERT_EQ(c->points.extraEnd[0], 8u);
    float conf;
    std::memcpy(&conf, c->points.extra.data(), 4);
    EXPECT_EQ(conf, 0.850855f);
    EXPECT_EQ(c->elements[1].size(), 69451u * 13u);
    EXPECT_EQ(c->elements[1][0], 3);
}

TEST(io_ply, BunnyRoundTripsThroughEveryEncoding) {
    auto original = load(kBunny);
    ASSERT_TRUE(original.ok()) << original.error().message;
    Contents current = *original;
    int step = 0;
    for (PlyEncoding e :
         {PlyEncoding::binary_little_endian, PlyEncoding::binary_big_endian, PlyEncoding::ascii,
          PlyEncoding::binary_big_endian, PlyEncoding::binary_little_endian}) {
        const std::string path = tempPath("bunny" + std::to_string(step++) + ".ply");
        ASSERT_TRUE(save(current, path, ply(e)).ok());
        auto back = load(path, 4096);
        ASSERT_TRUE(back.ok()) << back.error().message;
        EXPECT_EQ(back->layout.encoding, e);
        expectSameValues(*original, *back);
        current = *back;
    }
    // Binary little endian: 35947 * 20 + 69451 * 13 bytes after the header.
    std::FILE* f = std::fopen(tempPath("bunny4.ply").c_str(), "rb");
    ASSERT_NE(f, nullptr);
    std::fseek(f, 0, SEEK_END);
    const long size = std::ftell(f);
    std::fclose(f);
    EXPECT_GT(size, 35947L * 20 + 69451L * 13);
    EXPECT_LT(size, 35947L * 20 + 69451L * 13 + 400);
}

// A double PLY with normals, colours, a list per vertex and an element before the vertices.
const char* kRich =
    "ply\r\n"
    "format ascii 1.0\n"
    "comment made by hand\n"
    "obj_info a test\n"
    "element camera 1\n"
    "property float view_x\n"
    "property int8 id\n"
    "element vertex 3\n"
    "property uchar red\n"
    "property double x\n"
    "property double y\n"
    "property double z\n"
    "property float nx\n"
    "property float ny\n"
    "property float nz\n"
    "property list ushort int16 tags\n"
    "property uint32 label\n"
    "element face 2\n"
    "property list uchar uint vertex_indices\n"
    "end_header\n"
    "0.5 -7\n"
    "255 640000.123456789 850000.000000001 -1e-300 0 0 1 2 -1 32767 4294967295\n"
    "0 1 2 3 1 0 0 0 0\n"
    "7 nan inf -inf 0.6 0.8 0 1 -32768 17\n"
    "3 0 1 2\n"
    "4 0 1 2 1\n";

TEST(io_ply, RichFileRoundTripsThroughEveryEncoding) {
    writeText(tempPath("rich.ply"), kRich);
    auto original = load(tempPath("rich.ply"), 2);
    ASSERT_TRUE(original.ok()) << original.error().message;
    const PointLayout& l = original->layout;
    EXPECT_EQ(l.coordType, ScalarType::float64);
    EXPECT_TRUE(l.normals);
    EXPECT_EQ(l.vertexElement, 1u);
    EXPECT_EQ(original->points.xyz[0], 640000.123456789);
    EXPECT_EQ(original->points.xyz[1], 850000.000000001);
    EXPECT_EQ(original->points.xyz[2], -1e-300);
    EXPECT_TRUE(std::isnan(original->points.xyz[6]));
    EXPECT_EQ(original->points.xyz[7], INFINITY);
    EXPECT_EQ(original->points.normals[6], static_cast<double>(0.6f));
    // Vertex 0's extras: red (1) + tags (2 + 2*2) + label (4).
    EXPECT_EQ(original->points.extraEnd[0], 1u + 2u + 4u + 4u);
    EXPECT_EQ(original->points.extraEnd[1], original->points.extraEnd[0] + 1 + 2 + 4);
    int step = 0;
    for (PlyEncoding e :
         {PlyEncoding::binary_big_endian, PlyEncoding::binary_little_endian, PlyEncoding::ascii}) {
        const std::string path = tempPath("rich" + std::to_string(step++) + ".ply");
        ASSERT_TRUE(save(*original, path, ply(e), 2).ok());
        auto back = load(path, 1);
        ASSERT_TRUE(back.ok()) << back.error().message;
        ASSERT_EQ(back->points.size(), 3u);
        for (std::size_t i = 0; i < 9; ++i) {
            if (std::isnan(original->points.xyz[i]))
                EXPECT_TRUE(std::isnan(back->points.xyz[i]));
            else
                EXPECT_EQ(back->points.xyz[i], original->points.xyz[i]);
        }
        EXPECT_EQ(back->points.normals, original->points.normals);
        EXPECT_EQ(back->points.extra, original->points.extra);
        EXPECT_EQ(back->elements, original->elements);
        EXPECT_EQ(back->layout.headerLines, original->layout.headerLines);
    }
}

struct BadCase {
    const char* name;
    std::string contents;
    const char* message;
};

std::string header(const char* format, const char* vertexProps, int count, const char* rest = "") {
    return std::string("ply\nformat ") + format + " 1.0\nelement vertex " + std::to_string(count) +
           "\n" + vertexProps + rest + "end_header\n";
}

TEST(io_ply, RefusesBadFilesWithClearMessages) {
    const char* xyzf = "property float x\nproperty float y\nproperty float z\n";
    std::string binary = header("binary_little_endian", xyzf, 2);
    binary.append(std::string(12 * 2, '\0'));
    const std::vector<BadCase> cases{
        {"truncated binary", binary.substr(0, binary.size() - 5), "ends inside vertex 1 of 2"},
        {"truncated big endian",
         header("binary_big_endian", xyzf, 3) + std::string(12 * 2 + 11, '\0'),
         "ends inside vertex 2 of 3"},
        {"binary data after the last element", binary + "x", "data after the last element"},
        {"ascii too few", header("ascii", xyzf, 3) + "1 2 3\n4 5 6\n", "ends inside vertex 2 of 3"},
        {"ascii too many", header("ascii", xyzf, 1) + "1 2 3\n4 5 6\n",
         "counts disagree with the data"},
        {"faces too few",
         header("ascii", xyzf, 1, "element face 2\nproperty list uchar int vertex_indices\n") +
             "1 2 3\n3 0 0 0\n",
         "ends inside face 1 of 2"},
        {"unknown type", header("ascii", "property flaot x\n", 1) + "1\n",
         "unknown property type 'flaot'"},
        {"unknown list type",
         header("ascii", xyzf, 1, "property list uchar integer v\n") + "1 2 3 0\n",
         "unknown property type 'integer'"},
        {"non-numeric", header("ascii", xyzf, 1) + "1 abc 3\n",
         "vertex 0: property 'y': 'abc' is not a float"},
        {"int out of range", header("ascii", xyzf, 1, "property uchar red\n") + "1 2 3 256\n",
         "property 'red': '256' is not a uchar"},
        {"no end_header", "ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"},
        {"not ply", "plyx\n", "not a PLY file"},
        {"no format", "ply\nelement vertex 0\nproperty float x\nend_header\n", "no format"},
        {"bad format", "ply\nformat binary 1.0\nend_header\n", "unknown format 'binary'"},
        {"no vertex", "ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no vertex element"},
        {"no z", header("ascii", "property float x\nproperty float y\n", 0), "has no z"},
        {"int coordinates", header("ascii", "property int x\nproperty int y\nproperty int z\n", 0),
         "must be float or double"},
        {"mixed coordinates",
         header("ascii", "property float x\nproperty double y\nproperty float z\n", 0),
         "must have one type"},
        {"bad count", "ply\nformat ascii 1.0\nelement vertex -1\nend_header\n", "is not a count"},
        {"float list count", header("ascii", xyzf, 0, "property list float int v\n"),
         "a list count of type float"},
        {"duplicate property", header("ascii", "property float x\nproperty float x\n", 0),
         "given twice"},
        {"unknown keyword", "ply\nformat ascii 1.0\nelemnt vertex 1\nend_header\n",
         "unknown keyword 'elemnt'"},
    };
    for (const BadCase& c : cases) {
        const std::string path = tempPath("bad.ply");
        writeText(path, c.contents);
        auto r = load(path, 1);
        ASSERT_FALSE(r.ok()) << c.name;
        EXPECT_NE(r.error().message.find(c.message), std::string::npos)
            << c.name << ": " << r.error().message;
        EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << c.name;
        EXPECT_EQ(r.error().message.rfind(path, 0), 0u) << c.name << ": names the file";
    }
}

TEST(io_ply, ConversionsThatWouldLoseDataAreRefused) {
    auto bunny = load(kBunny);
    ASSERT_TRUE(bunny.ok());
    for (const char* f : {"f32", "f64", "xyz"}) {
        auto l = outputLayout(bunny->layout, *specFromName(f), std::nullopt, false);
        ASSERT_FALSE(l.ok()) << f;
        EXPECT_EQ(l.error().code, Errc::unsupported);
        EXPECT_NE(l.error().message.find("face"), std::string::npos) << l.error().message;
    }
    // A shard keeps only the vertices; xyz then holds the extras as columns.
    auto shard = outputLayout(bunny->layout, *specFromName("xyz"), 10, true);
    EXPECT_TRUE(shard.ok());
    auto raw = outputLayout(bunny->layout, *specFromName("f32"), 10, true);
    ASSERT_FALSE(raw.ok());
    EXPECT_NE(raw.error().message.find("beyond x y z"), std::string::npos);
    auto plyShard = outputLayout(bunny->layout, *specFromName("ply"), 10, true);
    ASSERT_TRUE(plyShard.ok());
    EXPECT_EQ(plyShard->elements.size(), 1u);
    EXPECT_EQ(plyShard->elements[0].count, 10u);
    EXPECT_EQ(plyShard->encoding, PlyEncoding::ascii);  // the input's, unless given
}

TEST(io_ply, FormatsByExtensionAndName) {
    EXPECT_EQ(specFromPath("a/b.PLY")->format, FileFormat::ply);
    EXPECT_EQ(specFromPath("b.xyz")->format, FileFormat::xyz);
    EXPECT_EQ(specFromPath("b.txt")->format, FileFormat::xyz);
    EXPECT_EQ(specFromPath("b.f64")->format, FileFormat::f64);
    auto bad = specFromPath("dir.ply/points.e57");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("unknown extension '.e57'"), std::string::npos);
    EXPECT_FALSE(specFromPath("noext").ok());
    EXPECT_EQ(specFromName("ply-binary-be")->encoding, PlyEncoding::binary_big_endian);
    EXPECT_TRUE(specFromName("ply-binary-be")->encodingGiven);
    EXPECT_FALSE(specFromName("e57").ok());
    EXPECT_EQ(specFromPath("scan.LAS")->format, FileFormat::las);  // test_io_las, test_io_pcd
    EXPECT_EQ(specFromName("pcd-ascii")->pcdEncoding, PcdEncoding::ascii);
}

}  // namespace
}  // namespace vqm::io

namespace vqm::io {
namespace {

TEST(io_ply, LongListsEndABatchEarlySoThatMemoryStaysBounded) {
    // 70 vertices, each with a list of 1,000,000 bytes: more than kMaxBatchExtraBytes in all.
    std::string file =
        "ply\nformat binary_little_endian 1.0\nelement vertex 70\nproperty float x\n"
        "property float y\nproperty float z\nproperty list uint uchar blob\nend_header\n";
    for (int i = 0; i < 70; ++i) {
        const float xyz[3] = {static_cast<float>(i), 0.0f, 0.0f};
        const std::uint32_t count = 1'000'000;
        file.append(reinterpret_cast<const char*>(xyz), 12);
        file.append(reinterpret_cast<const char*>(&count), 4);
        file.append(count, static_cast<char>(i));
    }
    writeText(tempPath("long.ply"), file);
    auto all = load(tempPath("long.ply"), 1000);
    ASSERT_TRUE(all.ok()) << all.error().message;
    EXPECT_EQ(all->points.size(), 70u);
    EXPECT_EQ(all->points.xyz[3 * 69], 69.0);
    EXPECT_EQ(all->points.extra.size(), 70u * 1'000'004u);
    EXPECT_EQ(all->points.extra.back(), 69);
    // One read stops once the extras pass the bound.
    test::OpenedReader r(tempPath("long.ply"), "ply");
    ASSERT_TRUE(r.reader.ok()) << r.reader.error().message;
    PointBatch b;
    test::expectBatchEndsAtTheExtrasBound(**r.reader, 1'000'004, b);
}

}  // namespace
}  // namespace vqm::io
