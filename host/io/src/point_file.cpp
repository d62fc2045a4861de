// What the formats share (point_file.hpp): names, specs by extension or name, output layouts,
// and the dispatch of openPointReader/openPointWriter to each format's file.
#include "vqm/io/point_file.hpp"
#include "vqm/io/pcd.hpp"

#include <algorithm>
#include <cctype>
#include <iterator>

#include "formats.hpp"

namespace vqm::io {

using namespace detail;

std::size_t scalarSize(ScalarType t) noexcept {
    switch (t) {
        case ScalarType::int8:
        case ScalarType::uint8:
            return 1;
        case ScalarType::int16:
        case ScalarType::uint16:
            return 2;
        case ScalarType::int32:
        case ScalarType::uint32:
        case ScalarType::float32:
            return 4;
        case ScalarType::float64:
            return 8;
    }
    return 0;
}

const char* scalarName(ScalarType t) noexcept {
    static const char* const names[] = {"char", "uchar", "short", "ushort",
                                        "int",  "uint",  "float", "double"};
    return names[static_cast<int>(t)];
}

const char* formatName(FileFormat f, PlyEncoding e) noexcept {
    static const char* const names[] = {"ply", "xyz", "f32",
                                        "f64", "las", "pcd"};  // FileFormat's order
    const auto i = static_cast<std::size_t>(f);
    if (f != FileFormat::ply && i < std::size(names)) return names[i];
    return e == PlyEncoding::ascii                  ? "ply-ascii"
           : e == PlyEncoding::binary_little_endian ? "ply-binary"
                                                    : "ply-binary-be";
}

const char* pcdEncodingName(PcdEncoding e) noexcept {
    return e == PcdEncoding::ascii    ? "ascii"
           : e == PcdEncoding::binary ? "binary"
                                      : "binary_compressed";
}

namespace {

// The format names of specFromName, and what each sets beyond FileSpec's defaults.
struct NamedSpec {
    const char* name;
    FileFormat format;
    bool encodingGiven;
    PlyEncoding encoding;
    PcdEncoding pcdEncoding;
};
constexpr auto kPly = FileFormat::ply, kPcd = FileFormat::pcd;
constexpr auto kLe = PlyEncoding::binary_little_endian;
constexpr auto kBin = PcdEncoding::binary;
constexpr NamedSpec kNamedSpecs[] = {
    {"ply", kPly, false, kLe, kBin},
    {"ply-ascii", kPly, true, PlyEncoding::ascii, kBin},
    {"ply-binary", kPly, true, kLe, kBin},
    {"ply-binary-be", kPly, true, PlyEncoding::binary_big_endian, kBin},
    {"xyz", FileFormat::xyz, false, kLe, kBin},
    {"f32", FileFormat::f32, false, kLe, kBin},
    {"f64", FileFormat::f64, false, kLe, kBin},
    {"las", FileFormat::las, false, kLe, kBin},
    {"pcd", kPcd, false, kLe, kBin},
    {"pcd-ascii", kPcd, true, kLe, PcdEncoding::ascii},
    {"pcd-binary", kPcd, true, kLe, kBin},
    {"pcd-binary-compressed", kPcd, true, kLe, PcdEncoding::binary_compressed},
};

}  // namespace

Result<FileSpec> specFromName(std::string_view name) {
    for (const NamedSpec& n : kNamedSpecs)
        if (name == n.name) {
            FileSpec s;
            s.format = n.format;
            s.encodingGiven = n.encodingGiven;
            s.encoding = n.encoding;
            s.pcdEncoding = n.pcdEncoding;
            return s;
        }
    if (name == "laz")
        return makeError(Errc::unsupported,
                         "LAZ (compressed LAS) is not supported: decompress it to LAS first");
    return makeError(Errc::invalid_argument,
                     "unknown format '" + std::string(name) +
                         "' (ply, ply-ascii, ply-binary, ply-binary-be, xyz, f32, f64, las, "
                         "pcd, pcd-ascii, pcd-binary, pcd-binary-compressed)");
}

Result<FileSpec> specFromPath(std::string_view path) {
    const std::size_t slash = path.rfind('/');
    const std::string_view base = slash == std::string_view::npos ? path : path.substr(slash + 1);
    const std::size_t dot = base.rfind('.');
    std::string ext = dot == std::string_view::npos ? "" : std::string(base.substr(dot + 1));
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == "ply" || ext == "xyz" || ext == "f32" || ext == "f64" || ext == "las" ||
        ext == "pcd")
        return specFromName(ext);
    if (ext == "txt" || ext == "pts") return specFromName("xyz");
    if (ext == "laz")
        return makeError(Errc::unsupported,
                         std::string(path) +
                             ": LAZ (compressed LAS) is not supported: decompress it to LAS first "
                             "(laszip -i IN.laz -o IN.las)");
    return makeError(Errc::invalid_argument,
                     std::string(path) + ": unknown extension '" + (ext.empty() ? "" : ".") + ext +
                         "' (.ply, .xyz, .txt, .pts, .f32, .f64, .las, .pcd; or "
                         "--in-format/--out-format)");
}

bool PointLayout::vertexExtras() const {
    if (format == FileFormat::las) return true;  // every record holds more than X Y Z
    if (format == FileFormat::pcd) return !pcd || pcd->fields.size() != (normals ? 6u : 3u);
    if (format != FileFormat::ply) return false;
    return elements[vertexElement].properties.size() != (normals ? 6u : 3u);
}
bool PointLayout::otherElements() const {
    return format == FileFormat::ply && elements.size() > 1;
}

void PointBatch::clear() {
    xyz.clear();
    xyzFloat.clear();
    normals.clear();
    extra.clear();
    extraEnd.clear();
    end = false;
}

Status PointReader::skip(std::uint64_t points) {
    PointBatch b;
    while (points != 0) {
        const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(points, 65536));
        if (auto s = read(b, n); !s) return s;
        if (b.end) return {};
        points -= n;
    }
    return {};
}

Status PointReader::readRecords(std::size_t, std::vector<unsigned char>&, std::size_t,
                                std::size_t& got) {
    got = 0;
    return {};
}

Status PointWriter::writeRecords(std::size_t, const std::vector<unsigned char>&, std::size_t) {
    return {};
}

Result<std::unique_ptr<PointReader>> openPointReader(int fd, std::string name, FileSpec spec) {
    switch (spec.format) {
        case FileFormat::ply:
            return openPlyReader(fd, std::move(name));
        case FileFormat::xyz:
            return makeXyzReader(fd, std::move(name));
        case FileFormat::f32:
        case FileFormat::f64:
            return openRawReader(fd, std::move(name), spec.format);
        case FileFormat::las:
            return openLasReader(fd, std::move(name));
        case FileFormat::pcd:
            return openPcdReader(fd, std::move(name));
    }
    return makeError(Errc::invalid_argument, "unknown format");
}

Result<PointLayout> outputLayout(const PointLayout& in, FileSpec out,
                                 std::optional<std::uint64_t> count, bool shard) {
    PointLayout l;
    l.format = out.format;
    l.count = count ? count : in.count;
    const bool lasOrPcd = in.format == FileFormat::las || in.format == FileFormat::pcd;
    if (lasOrPcd || out.format == FileFormat::las || out.format == FileFormat::pcd) {
        if (shard)
            return makeError(Errc::unsupported,
                             "--points shards of LAS and PCD files are not supported (their "
                             "headers describe the whole file)");
        if (out.format == FileFormat::las) return lasOutputLayout(in);
        if (out.format == FileFormat::pcd) return pcdOutputLayout(in, out);
        return makeError(Errc::unsupported, std::string("a ") + formatName(in.format, in.encoding) +
                                                " input is written as " +
                                                formatName(in.format, in.encoding) +
                                                " only (its attributes would be lost in " +
                                                formatName(out.format, out.encoding) + ")");
    }
    const std::string inName = formatName(in.format, in.encoding);
    if (out.format == FileFormat::ply) {
        if (in.format == FileFormat::ply) {
            l = in;
            l.count = count ? count : in.count;
            if (shard) {
                l.elements = {in.elements[in.vertexElement]};
                l.vertexElement = 0;
            }
            l.elements[l.vertexElement].count = l.count.value_or(0);
        } else {
            l.coordType = in.format == FileFormat::f32 ? ScalarType::float32 : ScalarType::float64;
            PlyElement v{"vertex", l.count.value_or(0), {}};
            for (const char* n : {"x", "y", "z"})
                v.properties.push_back({n, l.coordType, false, ScalarType::uint8});
            l.elements = {v};
            l.vertexElement = 0;
        }
        l.format = FileFormat::ply;
        l.encoding = out.encodingGiven || in.format != FileFormat::ply ? out.encoding : in.encoding;
        return l;
    }
    if (in.format == FileFormat::ply && !shard && in.otherElements())
        return makeError(Errc::unsupported, "the input has other elements than vertex (" +
                                                in.elements[in.vertexElement == 0 ? 1 : 0].name +
                                                "), which " + formatName(out.format, out.encoding) +
                                                " cannot hold: write PLY");
    if (out.format == FileFormat::xyz) {
        l.coordType = ScalarType::float64;
        return l;
    }
    if (in.format == FileFormat::ply && (in.vertexExtras() || in.normals))
        return makeError(Errc::unsupported, std::string("the input's vertices have properties "
                                                        "beyond x y z, which ") +
                                                formatName(out.format, out.encoding) +
                                                " cannot hold: write PLY or XYZ");
    l.coordType = out.format == FileFormat::f32 ? ScalarType::float32 : ScalarType::float64;
    return l;
}

Result<std::unique_ptr<PointWriter>> openPointWriter(int fd, std::string name,
                                                     const PointLayout& layout,
                                                     const PointLayout& source) {
    switch (layout.format) {
        case FileFormat::ply:
            return makePlyWriter(fd, std::move(name), layout, source);
        case FileFormat::xyz:
            return makeXyzWriter(fd, std::move(name), source);
        case FileFormat::f32:
        case FileFormat::f64:
            return makeRawWriter(fd, std::move(name), layout.format);
        case FileFormat::las:
            return makeLasWriter(fd, std::move(name), layout);
        case FileFormat::pcd:
            return makePcdWriter(fd, std::move(name), layout);
    }
    return makeError(Errc::invalid_argument, "unknown format");
}

}  // namespace vqm::io
