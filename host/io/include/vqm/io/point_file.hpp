// Streaming readers and writers of point files: PLY (ascii, binary_little_endian,
// binary_big_endian), XYZ text, raw packed float32 / float64 x,y,z (.f32, .f64), LAS 1.0-1.4
// (las.hpp) and PCD (ascii, binary, binary_compressed; pcd.hpp).
//
// Strict, so that they can be fuzzed. Nothing here knows of transforms or Vulkan: a reader hands
// out batches of points as packed double x,y,z (and nx,ny,nz when the file has normals) with
// every other per-point value kept alongside as bytes, a writer writes such batches back, in the
// same or another format. Each format is one source file in host/io/src; this header is their
// one interface (las.hpp and pcd.hpp add what their layouts carry).
//
// Memory: a reader or writer holds one I/O block (1 MiB) and the batch it is given, never the
// file (a PCD binary_compressed cloud aside, pcd.hpp). Every error is one message that names the
// file (the `name` given at open) and, for bad data, where it is ("vertex 12", "line 7");
// Errc::io for a failed read or write, Errc::parse for bad contents, Errc::unsupported for a
// conversion that would lose data or a file feature not supported.
//
// A reader or writer reads or writes the file descriptor it was opened on, which it does not
// own: the descriptor must stay open while it lives. After any error a reader or writer is not
// to be used further (but may be destroyed); a writer's file then holds a partial output.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vqm/result.hpp"

namespace vqm::io {

enum class FileFormat { ply, xyz, f32, f64, las, pcd };
enum class PlyEncoding { ascii, binary_little_endian, binary_big_endian };
enum class PcdEncoding { ascii, binary, binary_compressed };
// The PLY scalar types (both spellings are read: char/int8, uchar/uint8, ..., double/float64).
enum class ScalarType : std::uint8_t {
    int8,
    uint8,
    int16,
    uint16,
    int32,
    uint32,
    float32,
    float64
};

std::size_t scalarSize(ScalarType t) noexcept;
const char* scalarName(ScalarType t) noexcept;  // the PLY 1.0 name: "char", ..., "double"
const char* formatName(FileFormat f, PlyEncoding e) noexcept;  // "ply-ascii", "xyz", ...
const char* pcdEncodingName(PcdEncoding e) noexcept;           // "ascii", "binary", ...

struct LasInfo;  // las.hpp
struct PcdInfo;  // pcd.hpp

struct FileSpec {
    FileFormat format = FileFormat::xyz;
    // PLY only. For an output named by extension, `encodingGiven` is false and the encoding
    // follows the input (binary_little_endian from a non-PLY input).
    PlyEncoding encoding = PlyEncoding::binary_little_endian;
    bool encodingGiven = false;
    PcdEncoding pcdEncoding = PcdEncoding::binary;  // PCD only, as `encoding` for PLY
};

// By extension, case-insensitive: .ply, .xyz (.txt, .pts also read as x y z text), .f32, .f64,
// .las, .pcd. Errors: Errc::unsupported for .laz (the message names LAZ and how to decompress
// it), Errc::invalid_argument for any other extension (the message lists those known).
Result<FileSpec> specFromPath(std::string_view path);
// By name, for --in-format/--out-format: ply, ply-ascii, ply-binary (little endian),
// ply-binary-be, xyz, f32, f64, las, pcd, pcd-ascii, pcd-binary, pcd-binary-compressed; a name
// with an encoding sets encodingGiven. Errors: Errc::unsupported for laz, Errc::invalid_argument
// for any other name (the message lists those known).
Result<FileSpec> specFromName(std::string_view name);

struct PlyProperty {
    std::string name;
    ScalarType type = ScalarType::float32;  // the item type of a list
    bool list = false;
    ScalarType countType = ScalarType::uint8;
};
struct PlyElement {
    std::string name;
    std::uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

// What a file holds, as its reader found it or as a writer is to write it.
struct PointLayout {
    FileFormat format = FileFormat::xyz;
    PlyEncoding encoding = PlyEncoding::binary_little_endian;
    ScalarType coordType = ScalarType::float64;  // float32 or float64
    bool normals = false;                        // nx ny nz (PLY only)
    std::optional<std::uint64_t> count;          // points; unknown for XYZ text and pipes
    // PLY: the header. Comment and obj_info lines verbatim (without the line end), the
    // elements in file order, which of them is "vertex", and where x y z (nx ny nz) sit among
    // its properties; every other vertex property is an "extra".
    std::vector<std::string> headerLines;
    std::vector<PlyElement> elements;
    std::size_t vertexElement = 0;
    std::size_t xyzIndex[3] = {0, 1, 2};
    std::size_t normalIndex[3] = {0, 0, 0};
    // LAS: its header, VLRs and the output's scale and offset; elements[0] is the point
    // records, elements[1] (when present) the bytes after them (EVLRs), copied by
    // readRecords/writeRecords one byte a record. PCD: its header and fields.
    std::shared_ptr<LasInfo> las;
    std::shared_ptr<PcdInfo> pcd;
    PcdEncoding pcdEncoding = PcdEncoding::binary;

    // Whether a point carries values other than x y z (and normals), or the file holds other
    // elements (faces). XYZ text: false until a line with more columns has been read.
    bool vertexExtras() const;
    bool otherElements() const;
};

// A batch of points. `extra` holds each point's other values one point after another: for PLY
// its other vertex properties in file order, each in its declared type, little endian (a list
// as its count, then its items); for XYZ text the rest of its line after z, verbatim (its
// leading separator included, its line end not). extraEnd[i] is where point i's extras end.
struct PointBatch {
    std::vector<double> xyz;  // 3 per point
    // Instead of xyz, from a reader asked for float coordinates (PointReader::readFloat): the
    // fast path of .f32 to .f32, with no conversion on the way.
    std::vector<float> xyzFloat;
    std::vector<double> normals;  // 3 per point when the layout has normals, else empty
    std::vector<unsigned char> extra;
    std::vector<std::size_t> extraEnd;  // one per point when the source has extras, else empty
    bool end = false;                   // set by the reader: no points follow this batch
    std::size_t size() const { return (xyz.empty() ? xyzFloat.size() : xyz.size()) / 3; }
    void clear();
};

inline constexpr std::size_t kMaxBatchExtraBytes = std::size_t(64) << 20;

class PointReader {
  public:
    virtual ~PointReader() = default;
    const PointLayout& layout() const { return layout_; }
    // Replaces the batch's contents by the next up to `maxPoints` points, and sets batch.end
    // when no points follow. Fewer than maxPoints at the end, or when the batch's extras reach
    // kMaxBatchExtraBytes (long lists or XYZ lines), so that a batch's memory stays bounded
    // whatever the file holds. An error leaves the batch unspecified.
    virtual Status read(PointBatch& batch, std::size_t maxPoints) = 0;
    // Asks for float coordinates in PointBatch::xyzFloat; true when this reader gives them
    // (.f32 only). Every writer of float coordinates takes such batches.
    virtual bool readFloat() { return false; }
    // Skips `points` points (reading them where the format cannot seek), or to the end when
    // fewer follow. Errors: those of read().
    virtual Status skip(std::uint64_t points);
    // PLY: up to maxRecords records of element `e` (not the vertex element), in the canonical
    // encoding of PointBatch::extra, appended to `out`; `got` says how many (0: the element is
    // done). LAS: element 1, the bytes after the points, up to maxRecords (at most 1 MiB) a call.
    // Elements must be read in file order, the vertex element's points included, else
    // Errc::invalid_argument. Other formats have no other elements: got = 0. On an error `got`
    // is 0 and `out` may hold part of what was appended.
    virtual Status readRecords(std::size_t e, std::vector<unsigned char>& out,
                               std::size_t maxRecords, std::size_t& got);
    // After the last element: Errc::parse when data follows (the header's counts disagree with
    // it), Errc::invalid_argument when points or records are left unread (PLY, LAS, PCD).
    virtual Status finish() = 0;

  protected:
    PointLayout layout_;
};

// Called in order: begin(), write() for each batch, writeRecords() for each other element in
// file order, finish().
class PointWriter {
  public:
    virtual ~PointWriter() = default;
    // Writes the header (PLY, LAS, PCD). When the layout's count is unknown (XYZ text in), a PLY
    // header gets a padded count that finish() rewrites in place (the file must be seekable).
    // Errors: Errc::io; Errc::unsupported for a PCD binary_compressed cloud over 4 GiB.
    virtual Status begin() = 0;
    // Appends a batch, whose extras must be those of the layout's source (openPointWriter).
    // With textFloat, coordinates and normals in text formats are written in the shortest form
    // of their float value (the batch holds results of float arithmetic). Errors: Errc::io;
    // Errc::unsupported for XYZ columns beyond x y z to PLY; Errc::parse for a coordinate that
    // LAS's int32 cannot hold; Errc::invalid_argument for more points than a header's count.
    virtual Status write(const PointBatch& batch, bool textFloat) = 0;
    // `n` records of element e as PointReader::readRecords gives them (PLY: records, LAS: bytes).
    // Other formats ignore them.
    virtual Status writeRecords(std::size_t e, const std::vector<unsigned char>& records,
                                std::size_t n);
    // Flushes, and patches the header's counts (and LAS's bounds); `points` is how many were
    // written, Errc::invalid_argument when a known count disagrees. Errors also: Errc::io.
    virtual Status finish(std::uint64_t points) = 0;
};

// Opens a reader on fd (not owned) and reads the header: the returned reader's layout() is
// complete, and its count known except for XYZ text and raw formats from a pipe. For raw formats
// the count comes from the file's size, which must be a multiple of the point size. Errors: the
// header's (Errc::parse, Errc::unsupported, Errc::io); fd's position is then unspecified.
Result<std::unique_ptr<PointReader>> openPointReader(int fd, std::string name, FileSpec spec);

// The layout to write `in`'s points to `out` with: PLY keeps every property, comment and
// element of a PLY input (in `out`'s encoding); XYZ text holds x y z and further columns; raw
// formats hold x y z only. `count`: the points to be written (a shard) when not all of them;
// a shard of a PLY keeps only its vertex element. Errc::unsupported when data would be lost
// (a PLY with faces or extra properties to a raw file, faces to XYZ). A PLY written from a
// non-PLY input has x y z of the input's type (double from XYZ text).
Result<PointLayout> outputLayout(const PointLayout& in, FileSpec out,
                                 std::optional<std::uint64_t> count, bool shard);

// Opens a writer on fd (not owned) for `layout`, as outputLayout gave it for `source`, whose
// points come from a file of `source`'s layout (the canonical extras of one become the other's
// values). Writes nothing until begin().
Result<std::unique_ptr<PointWriter>> openPointWriter(int fd, std::string name,
                                                     const PointLayout& layout,
                                                     const PointLayout& source);

}  // namespace vqm::io
