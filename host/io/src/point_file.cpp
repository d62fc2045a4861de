// PLY, XYZ text and raw .f32/.f64 readers and writers (point_file.hpp).
#include "vqm/io/point_file.hpp"
#include "vqm/io/pcd.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include "byte_stream.hpp"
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
    switch (f) {
        case FileFormat::xyz:
            return "xyz";
        case FileFormat::f32:
            return "f32";
        case FileFormat::f64:
            return "f64";
        case FileFormat::las:
            return "las";
        case FileFormat::pcd:
            return "pcd";
        case FileFormat::ply:
            break;
    }
    return e == PlyEncoding::ascii                  ? "ply-ascii"
           : e == PlyEncoding::binary_little_endian ? "ply-binary"
                                                    : "ply-binary-be";
}

const char* pcdEncodingName(PcdEncoding e) noexcept {
    return e == PcdEncoding::ascii    ? "ascii"
           : e == PcdEncoding::binary ? "binary"
                                      : "binary_compressed";
}

Result<FileSpec> specFromName(std::string_view name) {
    FileSpec s;
    if (name == "ply") {
        s.format = FileFormat::ply;
    } else if (name == "ply-ascii" || name == "ply-binary" || name == "ply-binary-be") {
        s.format = FileFormat::ply;
        s.encodingGiven = true;
        s.encoding = name == "ply-ascii"    ? PlyEncoding::ascii
                     : name == "ply-binary" ? PlyEncoding::binary_little_endian
                                            : PlyEncoding::binary_big_endian;
    } else if (name == "xyz") {
        s.format = FileFormat::xyz;
    } else if (name == "f32") {
        s.format = FileFormat::f32;
    } else if (name == "f64") {
        s.format = FileFormat::f64;
    } else if (name == "las") {
        s.format = FileFormat::las;
    } else if (name == "laz") {
        return makeError(Errc::unsupported,
                         "LAZ (compressed LAS) is not supported: decompress it to LAS first");
    } else if (name == "pcd") {
        s.format = FileFormat::pcd;
    } else if (name == "pcd-ascii" || name == "pcd-binary" || name == "pcd-binary-compressed") {
        s.format = FileFormat::pcd;
        s.encodingGiven = true;
        s.pcdEncoding = name == "pcd-ascii"    ? PcdEncoding::ascii
                        : name == "pcd-binary" ? PcdEncoding::binary
                                               : PcdEncoding::binary_compressed;
    } else {
        return makeError(Errc::invalid_argument,
                         "unknown format '" + std::string(name) +
                             "' (ply, ply-ascii, ply-binary, ply-binary-be, xyz, f32, f64, las, "
                             "pcd, pcd-ascii, pcd-binary, pcd-binary-compressed)");
    }
    return s;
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

namespace {

// Which vertex property a slot is: -1 an extra, 0..2 x y z, 3..5 nx ny nz.
std::vector<int> vertexRoles(const PointLayout& l) {
    std::vector<int> roles(l.elements[l.vertexElement].properties.size(), -1);
    for (int k = 0; k < 3; ++k) roles[l.xyzIndex[k]] = k;
    if (l.normals)
        for (int k = 0; k < 3; ++k) roles[l.normalIndex[k]] = 3 + k;
    return roles;
}

// ---------------------------------------------------------------------------------------------
// PLY

std::optional<ScalarType> parseType(std::string_view t) {
    static const std::pair<const char*, ScalarType> names[] = {
        {"char", ScalarType::int8},      {"int8", ScalarType::int8},
        {"uchar", ScalarType::uint8},    {"uint8", ScalarType::uint8},
        {"short", ScalarType::int16},    {"int16", ScalarType::int16},
        {"ushort", ScalarType::uint16},  {"uint16", ScalarType::uint16},
        {"int", ScalarType::int32},      {"int32", ScalarType::int32},
        {"uint", ScalarType::uint32},    {"uint32", ScalarType::uint32},
        {"float", ScalarType::float32},  {"float32", ScalarType::float32},
        {"double", ScalarType::float64}, {"float64", ScalarType::float64}};
    for (const auto& [n, s] : names)
        if (t == n) return s;
    return std::nullopt;
}

std::vector<std::string_view> words(std::string_view line) {
    std::vector<std::string_view> w;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
        if (j > i) w.push_back(line.substr(i, j - i));
        i = j;
    }
    return w;
}

std::string clip(std::string_view s) {
    std::string out;
    for (char c : s.substr(0, 40))
        out += (static_cast<unsigned char>(c) < 32 || c == 127) ? '?' : c;
    if (s.size() > 40) out += "...";
    return out;
}

class PlyReader final : public PointReader {
  public:
    PlyReader(int fd, std::string name) : in_(fd, std::move(name)) {}

    Status open() {
        layout_.format = FileFormat::ply;
        std::string_view line;
        std::size_t lineNo = 0, headerBytes = 0;
        bool formatSeen = false, vertexSeen = false;
        auto bad = [&](const std::string& what) {
            return makeError(Errc::parse, in_.name() + ": PLY header line " +
                                              std::to_string(lineNo) + ": " + what);
        };
        while (true) {
            auto more = in_.line(line);
            if (!more) return more.error();
            ++lineNo;
            if (!*more)
                return makeError(Errc::parse, in_.name() + ": the PLY header has no end_header");
            headerBytes += line.size() + 1;
            if (headerBytes > (std::size_t(1) << 20))
                return makeError(Errc::parse, in_.name() + ": a PLY header longer than 1 MiB");
            if (lineNo == 1) {
                if (line != "ply")
                    return makeError(Errc::parse, in_.name() + ": not a PLY file (no 'ply' line)");
                continue;
            }
            const auto w = words(line);
            if (w.empty()) continue;
            if (w[0] == "comment" || w[0] == "obj_info") {
                layout_.headerLines.emplace_back(line);
            } else if (w[0] == "format") {
                if (formatSeen) return bad("format given twice");
                if (w.size() != 3 || w[2] != "1.0") return bad("expected 'format ENCODING 1.0'");
                formatSeen = true;
                if (w[1] == "ascii") {
                    layout_.encoding = PlyEncoding::ascii;
                } else if (w[1] == "binary_little_endian") {
                    layout_.encoding = PlyEncoding::binary_little_endian;
                } else if (w[1] == "binary_big_endian") {
                    layout_.encoding = PlyEncoding::binary_big_endian;
                } else {
                    return bad("unknown format '" + clip(w[1]) + "'");
                }
            } else if (w[0] == "element") {
                if (w.size() != 3) return bad("expected 'element NAME COUNT'");
                PlyElement e;
                e.name = std::string(w[1]);
                std::uint64_t count = 0;
                const auto [p, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), count);
                if (ec != std::errc() || p != w[2].data() + w[2].size())
                    return bad("element count '" + clip(w[2]) + "' is not a count");
                e.count = count;
                if (e.name == "vertex") {
                    if (vertexSeen) return bad("a second vertex element");
                    vertexSeen = true;
                    layout_.vertexElement = layout_.elements.size();
                }
                layout_.elements.push_back(std::move(e));
            } else if (w[0] == "property") {
                if (layout_.elements.empty()) return bad("a property before any element");
                PlyProperty prop;
                if (w.size() == 5 && w[1] == "list") {
                    const auto ct = parseType(w[2]), it = parseType(w[3]);
                    if (!ct) return bad("unknown property type '" + clip(w[2]) + "'");
                    if (!it) return bad("unknown property type '" + clip(w[3]) + "'");
                    if (*ct == ScalarType::float32 || *ct == ScalarType::float64)
                        return bad("a list count of type " + std::string(w[2]));
                    prop.list = true;
                    prop.countType = *ct;
                    prop.type = *it;
                    prop.name = std::string(w[4]);
                } else if (w.size() == 3) {
                    const auto t = parseType(w[1]);
                    if (!t) return bad("unknown property type '" + clip(w[1]) + "'");
                    prop.type = *t;
                    prop.name = std::string(w[2]);
                } else {
                    return bad("expected 'property TYPE NAME' or 'property list COUNT ITEM NAME'");
                }
                for (const auto& other : layout_.elements.back().properties)
                    if (other.name == prop.name)
                        return bad("property '" + clip(prop.name) + "' given twice");
                layout_.elements.back().properties.push_back(std::move(prop));
            } else if (w[0] == "end_header") {
                break;
            } else {
                return bad("unknown keyword '" + clip(w[0]) + "'");
            }
        }
        if (!formatSeen)
            return makeError(Errc::parse, in_.name() + ": the PLY header has no format line");
        if (!vertexSeen)
            return makeError(Errc::parse, in_.name() + ": the PLY file has no vertex element");
        const PlyElement& v = layout_.elements[layout_.vertexElement];
        auto find = [&](const char* n) -> std::optional<std::size_t> {
            for (std::size_t i = 0; i < v.properties.size(); ++i)
                if (v.properties[i].name == n) return i;
            return std::nullopt;
        };
        const char* xyz[3] = {"x", "y", "z"};
        for (int k = 0; k < 3; ++k) {
            const auto i = find(xyz[k]);
            if (!i)
                return makeError(Errc::parse, in_.name() + ": the vertex element has no " + xyz[k]);
            const PlyProperty& p = v.properties[*i];
            if (p.list || (p.type != ScalarType::float32 && p.type != ScalarType::float64))
                return makeError(Errc::unsupported,
                                 in_.name() + ": vertex " + xyz[k] + " must be float or double");
            if (k > 0 && p.type != layout_.coordType)
                return makeError(Errc::unsupported,
                                 in_.name() + ": vertex x, y and z must have one type");
            layout_.coordType = p.type;
            layout_.xyzIndex[k] = *i;
        }
        const char* nxyz[3] = {"nx", "ny", "nz"};
        layout_.normals = true;
        for (int k = 0; k < 3; ++k) {
            const auto i = find(nxyz[k]);
            if (!i || v.properties[*i].list ||
                (v.properties[*i].type != ScalarType::float32 &&
                 v.properties[*i].type != ScalarType::float64)) {
                layout_.normals = false;
                break;
            }
            layout_.normalIndex[k] = *i;
        }
        layout_.count = v.count;
        roles_ = vertexRoles(layout_);
        return {};
    }

    Status read(PointBatch& b, std::size_t maxPoints) override {
        b.clear();
        if (auto s = advanceTo(layout_.vertexElement); !s) return s;
        const PlyElement& v = layout_.elements[layout_.vertexElement];
        const std::size_t n =
            static_cast<std::size_t>(std::min<std::uint64_t>(maxPoints, v.count - done_));
        b.xyz.resize(3 * n);
        if (layout_.normals) b.normals.resize(3 * n);
        const bool extras = layout_.vertexExtras();
        if (extras) b.extraEnd.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            double vals[6];
            if (auto s = record(v, done_ + i, &b.extra, vals); !s) return s;
            for (int k = 0; k < 3; ++k) b.xyz[3 * i + k] = vals[k];
            if (layout_.normals)
                for (int k = 0; k < 3; ++k) b.normals[3 * i + k] = vals[3 + k];
            if (extras) {
                b.extraEnd[i] = b.extra.size();
                if (b.extra.size() >= kMaxBatchExtraBytes && i + 1 < n) {  // stop early
                    b.xyz.resize(3 * (i + 1));
                    if (layout_.normals) b.normals.resize(3 * (i + 1));
                    b.extraEnd.resize(i + 1);
                    done_ += i + 1;
                    return {};
                }
            }
        }
        done_ += n;
        b.end = done_ == v.count;
        return {};
    }

    Status readRecords(std::size_t e, std::vector<unsigned char>& out, std::size_t maxRecords,
                       std::size_t& got) override {
        got = 0;
        if (auto s = advanceTo(e); !s) return s;
        const PlyElement& el = layout_.elements[e];
        const std::size_t n =
            static_cast<std::size_t>(std::min<std::uint64_t>(maxRecords, el.count - done_));
        for (std::size_t i = 0; i < n; ++i)
            if (auto s = record(el, done_ + i, &out, nullptr); !s) return s;
        done_ += n;
        got = n;
        return {};
    }

    Status finish() override {
        if (auto s = advanceTo(layout_.elements.size()); !s) return s;
        auto end = in_.atEnd(layout_.encoding == PlyEncoding::ascii);
        if (!end) return end.error();
        if (!*end)
            return makeError(Errc::parse, in_.name() +
                                              ": data after the last element (the header's "
                                              "counts disagree with the data)");
        return {};
    }

  private:
    // Moves to element e, which must be the current one or follow only finished elements.
    Status advanceTo(std::size_t e) {
        while (current_ < e) {
            if (done_ < layout_.elements[current_].count)
                return makeError(Errc::invalid_argument,
                                 in_.name() + ": elements must be read in file order");
            ++current_;
            done_ = 0;
        }
        return {};
    }

    Error truncated(const PlyElement& el, std::uint64_t index) const {
        return makeError(Errc::parse, in_.name() + ": the file ends inside " + el.name + " " +
                                          std::to_string(index) + " of " +
                                          std::to_string(el.count) +
                                          " (truncated, or the header's counts disagree with "
                                          "the data)");
    }

    // One record of el: values of roles 0..5 (vertex) into vals, the rest appended to extra.
    Status record(const PlyElement& el, std::uint64_t index, std::vector<unsigned char>* extra,
                  double* vals) {
        const bool vertex = vals != nullptr;
        for (std::size_t p = 0; p < el.properties.size(); ++p) {
            const PlyProperty& prop = el.properties[p];
            const int role = vertex ? roles_[p] : -1;
            std::size_t items = 1;
            if (prop.list) {
                unsigned char c[8];
                if (auto s = scalar(el, index, prop, prop.countType, c); !s) return s;
                const double cnt = loadScalar(c, prop.countType);
                if (cnt < 0)
                    return makeError(Errc::parse, in_.name() + ": " + el.name + " " +
                                                      std::to_string(index) + ": property '" +
                                                      prop.name + "' has a negative count");
                items = static_cast<std::size_t>(cnt);
                extra->insert(extra->end(), c, c + scalarSize(prop.countType));
                if (layout_.encoding != PlyEncoding::ascii) {
                    if (auto st = binaryItems(el, index, prop.type, items, *extra); !st) return st;
                    continue;
                }
            }
            for (std::size_t k = 0; k < items; ++k) {
                unsigned char c[8];
                if (auto s = scalar(el, index, prop, prop.type, c); !s) return s;
                if (role >= 0)
                    vals[role] = loadScalar(c, prop.type);
                else
                    extra->insert(extra->end(), c, c + scalarSize(prop.type));
            }
        }
        return {};
    }

    // A binary list's items appended to out, in blocks (a bad count cannot make it allocate
    // more than the file holds).
    Status binaryItems(const PlyElement& el, std::uint64_t index, ScalarType t, std::size_t items,
                       std::vector<unsigned char>& out) {
        const std::size_t size = scalarSize(t);
        while (items != 0) {
            const std::size_t k = std::min<std::size_t>(items, kBlock / size);
            const std::size_t at = out.size();
            out.resize(at + k * size);
            auto got = in_.read(out.data() + at, k * size);
            if (!got) return got.error();
            if (*got < k * size) return truncated(el, index);
            if (layout_.encoding == PlyEncoding::binary_big_endian && size > 1)
                for (std::size_t i = 0; i < k; ++i) byteswap(out.data() + at + i * size, size);
            items -= k;
        }
        return {};
    }

    // One scalar of type t, little endian, into dst.
    Status scalar(const PlyElement& el, std::uint64_t index, const PlyProperty& prop, ScalarType t,
                  unsigned char* dst) {
        if (layout_.encoding == PlyEncoding::ascii) {
            auto tok = in_.token();
            if (!tok) return tok.error();
            if (tok->empty()) return truncated(el, index);
            if (!parseScalar(*tok, t, dst))
                return makeError(Errc::parse, in_.name() + ": " + el.name + " " +
                                                  std::to_string(index) + ": property '" +
                                                  prop.name + "': '" + clip(*tok) + "' is not a " +
                                                  scalarName(t));
            return {};
        }
        const std::size_t size = scalarSize(t);
        auto got = in_.want(size);
        if (!got) return got.error();
        if (*got < size) return truncated(el, index);
        std::memcpy(dst, in_.data(), size);
        in_.consume(size);
        if (layout_.encoding == PlyEncoding::binary_big_endian) byteswap(dst, size);
        return {};
    }

    ByteReader in_;
    std::vector<int> roles_;
    std::size_t current_ = 0;  // the element being read
    std::uint64_t done_ = 0;   // records of it read so far
};

class PlyWriter final : public PointWriter {
  public:
    PlyWriter(int fd, std::string name, PointLayout layout, PointLayout source)
        : out_(fd, std::move(name)), layout_(std::move(layout)), source_(std::move(source)) {
        roles_ = vertexRoles(layout_);
    }

    Status begin() override {
        std::string h = "ply\nformat ";
        h += layout_.encoding == PlyEncoding::ascii                  ? "ascii"
             : layout_.encoding == PlyEncoding::binary_little_endian ? "binary_little_endian"
                                                                     : "binary_big_endian";
        h += " 1.0\n";
        for (const auto& c : layout_.headerLines) h += c + "\n";
        for (std::size_t e = 0; e < layout_.elements.size(); ++e) {
            const PlyElement& el = layout_.elements[e];
            h += "element " + el.name + " ";
            if (e == layout_.vertexElement && !layout_.count) {
                countOffset_ = h.size();
                h += std::string(20, ' ');  // rewritten by finish()
            } else {
                h += std::to_string(e == layout_.vertexElement ? *layout_.count : el.count);
            }
            h += "\n";
            for (const auto& p : el.properties) {
                h += "property ";
                if (p.list) h += std::string("list ") + scalarName(p.countType) + " ";
                h += std::string(scalarName(p.type)) + " " + p.name + "\n";
            }
        }
        h += "end_header\n";
        return out_.put(h);
    }

    Status write(const PointBatch& b, bool) override {
        const PlyElement& v = layout_.elements[layout_.vertexElement];
        if (!b.extraEnd.empty() && source_.format != FileFormat::ply)
            for (std::size_t i = 0; i < b.size(); ++i)
                if (b.extraEnd[i] != (i == 0 ? 0 : b.extraEnd[i - 1]))
                    return makeError(Errc::unsupported,
                                     out_.name() +
                                         ": a point with columns beyond x y z cannot be "
                                         "written to PLY (write XYZ text instead)");
        const bool extras = layout_.vertexExtras();
        std::string text;
        for (std::size_t i = 0; i < b.size(); ++i) {
            const unsigned char* ex =
                extras ? b.extra.data() + (i == 0 ? 0 : b.extraEnd[i - 1]) : nullptr;
            text.clear();
            for (std::size_t p = 0; p < v.properties.size(); ++p) {
                const PlyProperty& prop = v.properties[p];
                const int role = roles_[p];
                if (role >= 0) {
                    const double val = role < 3 ? b.xyz[3 * i + role] : b.normals[3 * i + role - 3];
                    unsigned char c[8];
                    storeScalar(val, prop.type, c);
                    if (auto s = emit(c, prop.type, text, p == 0); !s) return s;
                    continue;
                }
                std::size_t items = 1;
                if (prop.list) {
                    items = static_cast<std::size_t>(loadScalar(ex, prop.countType));
                    if (auto s = emit(ex, prop.countType, text, p == 0); !s) return s;
                    ex += scalarSize(prop.countType);
                }
                for (std::size_t k = 0; k < items; ++k) {
                    if (auto s = emit(ex, prop.type, text, p == 0 && !prop.list && k == 0); !s)
                        return s;
                    ex += scalarSize(prop.type);
                }
            }
            if (layout_.encoding == PlyEncoding::ascii) {
                text += '\n';
                if (auto s = out_.put(text); !s) return s;
            }
        }
        return {};
    }

    Status writeRecords(std::size_t e, const std::vector<unsigned char>& records,
                        std::size_t n) override {
        const PlyElement& el = layout_.elements[e];
        const unsigned char* p = records.data();
        std::string text;
        for (std::size_t r = 0; r < n; ++r) {
            text.clear();
            bool first = true;
            for (const auto& prop : el.properties) {
                std::size_t items = 1;
                if (prop.list) {
                    items = static_cast<std::size_t>(loadScalar(p, prop.countType));
                    if (auto s = emit(p, prop.countType, text, first); !s) return s;
                    first = false;
                    p += scalarSize(prop.countType);
                }
                for (std::size_t k = 0; k < items; ++k) {
                    if (auto s = emit(p, prop.type, text, first); !s) return s;
                    first = false;
                    p += scalarSize(prop.type);
                }
            }
            if (layout_.encoding == PlyEncoding::ascii) {
                text += '\n';
                if (auto s = out_.put(text); !s) return s;
            }
        }
        return {};
    }

    Status finish(std::uint64_t points) override {
        if (auto s = out_.flush(); !s) return s;
        if (countOffset_ != 0) {
            std::string c = std::to_string(points);
            c.resize(20, ' ');
            return out_.patch(countOffset_, c);
        }
        if (layout_.count && *layout_.count != points)
            return makeError(Errc::invalid_argument, out_.name() + ": " + std::to_string(points) +
                                                         " points written where the header says " +
                                                         std::to_string(*layout_.count));
        return {};
    }

  private:
    // One little-endian scalar: text (ascii) or bytes in the file's order.
    Status emit(const unsigned char* p, ScalarType t, std::string& text, bool first) {
        if (layout_.encoding == PlyEncoding::ascii) {
            if (!first) text += ' ';
            formatScalar(p, t, text);
            return {};
        }
        unsigned char c[8];
        const std::size_t size = scalarSize(t);
        std::memcpy(c, p, size);
        if (layout_.encoding == PlyEncoding::binary_big_endian) byteswap(c, size);
        return out_.put(c, size);
    }

    ByteWriter out_;
    PointLayout layout_, source_;
    std::vector<int> roles_;
    std::size_t countOffset_ = 0;
};

// ---------------------------------------------------------------------------------------------
// XYZ text

class XyzReader final : public PointReader {
  public:
    XyzReader(int fd, std::string name) : in_(fd, std::move(name)) {
        layout_.format = FileFormat::xyz;
        layout_.coordType = ScalarType::float64;
    }
    Status read(PointBatch& b, std::size_t maxPoints) override {
        b.clear();
        std::string_view line;
        while (b.size() < maxPoints) {
            if (b.extra.size() >= kMaxBatchExtraBytes) return {};
            auto more = in_.line(line);
            if (!more) return more.error();
            if (!*more) {
                b.end = true;
                break;
            }
            ++lineNo_;
            std::size_t i = 0;
            auto blank = [&](char c) { return c == ' ' || c == '\t'; };
            while (i < line.size() && blank(line[i])) ++i;
            if (i == line.size() || line[i] == '#') continue;
            double v[3];
            for (int k = 0; k < 3; ++k) {
                while (i < line.size() && blank(line[i])) ++i;
                std::size_t j = i;
                while (j < line.size() && !blank(line[j])) ++j;
                if (j == i)
                    return makeError(Errc::parse, in_.name() + ": line " + std::to_string(lineNo_) +
                                                      ": fewer than 3 numbers");
                if (!parseDouble(line.substr(i, j - i), v[k]))
                    return makeError(Errc::parse, in_.name() + ": line " + std::to_string(lineNo_) +
                                                      ": '" + clip(line.substr(i, j - i)) +
                                                      "' is not a number");
                i = j;
            }
            b.xyz.insert(b.xyz.end(), v, v + 3);
            const std::string_view rest = line.substr(i);
            b.extra.insert(b.extra.end(), rest.begin(), rest.end());
            b.extraEnd.push_back(b.extra.size());
        }
        return {};
    }
    Status finish() override { return {}; }

  private:
    ByteReader in_;
    std::uint64_t lineNo_ = 0;
};

class XyzWriter final : public PointWriter {
  public:
    XyzWriter(int fd, std::string name, PointLayout source)
        : out_(fd, std::move(name)), source_(std::move(source)) {
        if (source_.format == FileFormat::ply) roles_ = vertexRoles(source_);
    }
    Status begin() override { return {}; }
    Status write(const PointBatch& b, bool textFloat) override {
        std::string text;
        auto num = [&](double v) {
            if (textFloat)
                formatFloat(static_cast<float>(v), text);
            else
                formatDouble(v, text);
        };
        const PlyElement* v =
            source_.format == FileFormat::ply ? &source_.elements[source_.vertexElement] : nullptr;
        for (std::size_t i = 0; i < b.size(); ++i) {
            for (int k = 0; k < 3; ++k) {
                if (k) text += ' ';
                num(b.xyz[3 * i + k]);
            }
            const std::size_t from = b.extraEnd.empty() || i == 0 ? 0 : b.extraEnd[i - 1];
            if (v == nullptr) {
                if (!b.extraEnd.empty())
                    text.append(reinterpret_cast<const char*>(b.extra.data()) + from,
                                b.extraEnd[i] - from);
            } else {
                const unsigned char* ex = b.extra.data() + from;
                for (std::size_t p = 0; p < v->properties.size(); ++p) {
                    const PlyProperty& prop = v->properties[p];
                    const int role = roles_[p];
                    if (role >= 0 && role < 3) continue;
                    text += ' ';
                    if (role >= 3) {
                        num(b.normals[3 * i + role - 3]);
                        continue;
                    }
                    std::size_t items = 1;
                    if (prop.list) {
                        items = static_cast<std::size_t>(loadScalar(ex, prop.countType));
                        formatScalar(ex, prop.countType, text);
                        ex += scalarSize(prop.countType);
                    }
                    for (std::size_t k = 0; k < items; ++k) {
                        if (prop.list) text += ' ';
                        formatScalar(ex, prop.type, text);
                        ex += scalarSize(prop.type);
                    }
                }
            }
            text += '\n';
            if (text.size() > 65536) {
                if (auto s = out_.put(text); !s) return s;
                text.clear();
            }
        }
        return out_.put(text);
    }
    Status finish(std::uint64_t) override { return out_.flush(); }

  private:
    ByteWriter out_;
    PointLayout source_;
    std::vector<int> roles_;
};

// ---------------------------------------------------------------------------------------------
// Raw packed float32 / float64

template <typename T>
class RawReader final : public PointReader {
  public:
    RawReader(int fd, std::string name) : fd_(fd), in_(fd, std::move(name)) {
        layout_.format = sizeof(T) == 4 ? FileFormat::f32 : FileFormat::f64;
        layout_.coordType = sizeof(T) == 4 ? ScalarType::float32 : ScalarType::float64;
    }
    Status open() {
        struct stat st {};
        if (::fstat(fd_, &st) == 0 && S_ISREG(st.st_mode)) {
            const auto size = static_cast<std::uint64_t>(st.st_size);
            if (size % (3 * sizeof(T)) != 0)
                return makeError(Errc::parse, in_.name() + ": its size, " + std::to_string(size) +
                                                  " bytes, is not a multiple of " +
                                                  std::to_string(3 * sizeof(T)) +
                                                  " (packed x y z; truncated?)");
            layout_.count = size / (3 * sizeof(T));
            seekable_ = true;
        }
        return {};
    }
    bool readFloat() override {
        floats_ = sizeof(T) == sizeof(float);
        return floats_;
    }
    Status read(PointBatch& b, std::size_t maxPoints) override {
        b.clear();
        if constexpr (sizeof(T) == sizeof(float)) {
            if (floats_) {
                b.xyzFloat.resize(3 * maxPoints);
                auto got = in_.read(b.xyzFloat.data(), b.xyzFloat.size() * sizeof(T));
                if (!got) return got.error();
                if (*got % (3 * sizeof(T)) != 0)
                    return makeError(Errc::parse,
                                     in_.name() + ": the file ends inside point " +
                                         std::to_string(done_ + *got / (3 * sizeof(T))) +
                                         " (truncated)");
                b.xyzFloat.resize(*got / sizeof(T));
                done_ += *got / (3 * sizeof(T));
                b.end =
                    *got < 3 * maxPoints * sizeof(T) || (layout_.count && done_ == *layout_.count);
                return {};
            }
        }
        buf_.resize(3 * maxPoints);
        auto got = in_.read(buf_.data(), buf_.size() * sizeof(T));
        if (!got) return got.error();
        if (*got % (3 * sizeof(T)) != 0)
            return makeError(Errc::parse, in_.name() + ": the file ends inside point " +
                                              std::to_string(done_ + *got / (3 * sizeof(T))) +
                                              " (truncated)");
        const std::size_t n = *got / sizeof(T);
        b.xyz.resize(n);
        for (std::size_t i = 0; i < n; ++i) b.xyz[i] = static_cast<double>(buf_[i]);
        done_ += n / 3;
        b.end = *got < 3 * maxPoints * sizeof(T) || (layout_.count && done_ == *layout_.count);
        return {};
    }
    Status skip(std::uint64_t points) override {
        if (!seekable_) return PointReader::skip(points);
        points = std::min(points, *layout_.count - done_);
        if (::lseek(fd_, static_cast<off_t>(points * 3 * sizeof(T)), SEEK_CUR) < 0)
            return ioError(in_.name(), "seek", errno);
        done_ += points;
        return {};
    }
    Status finish() override { return {}; }

  private:
    int fd_;
    ByteReader in_;
    std::vector<T> buf_;
    std::uint64_t done_ = 0;
    bool seekable_ = false;
    bool floats_ = false;
};

template <typename T>
class RawWriter final : public PointWriter {
  public:
    RawWriter(int fd, std::string name) : out_(fd, std::move(name)) {}
    Status begin() override { return {}; }
    Status write(const PointBatch& b, bool) override {
        if constexpr (sizeof(T) == sizeof(float))
            if (b.xyz.empty()) return out_.put(b.xyzFloat.data(), b.xyzFloat.size() * sizeof(T));
        if (b.xyz.empty()) {  // float coordinates to .f64
            buf_.assign(b.xyzFloat.begin(), b.xyzFloat.end());
            return out_.put(buf_.data(), buf_.size() * sizeof(T));
        }
        buf_.resize(b.xyz.size());
        for (std::size_t i = 0; i < b.xyz.size(); ++i) buf_[i] = static_cast<T>(b.xyz[i]);
        return out_.put(buf_.data(), buf_.size() * sizeof(T));
    }
    Status finish(std::uint64_t) override { return out_.flush(); }

  private:
    ByteWriter out_;
    std::vector<T> buf_;
};

}  // namespace

Result<std::unique_ptr<PointReader>> openPointReader(int fd, std::string name, FileSpec spec) {
    switch (spec.format) {
        case FileFormat::ply: {
            auto r = std::make_unique<PlyReader>(fd, std::move(name));
            if (auto s = r->open(); !s) return s.error();
            return std::unique_ptr<PointReader>(std::move(r));
        }
        case FileFormat::xyz:
            return std::unique_ptr<PointReader>(std::make_unique<XyzReader>(fd, std::move(name)));
        case FileFormat::f32: {
            auto r = std::make_unique<RawReader<float>>(fd, std::move(name));
            if (auto s = r->open(); !s) return s.error();
            return std::unique_ptr<PointReader>(std::move(r));
        }
        case FileFormat::f64: {
            auto r = std::make_unique<RawReader<double>>(fd, std::move(name));
            if (auto s = r->open(); !s) return s.error();
            return std::unique_ptr<PointReader>(std::move(r));
        }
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
            return std::unique_ptr<PointWriter>(
                std::make_unique<PlyWriter>(fd, std::move(name), layout, source));
        case FileFormat::xyz:
            return std::unique_ptr<PointWriter>(
                std::make_unique<XyzWriter>(fd, std::move(name), source));
        case FileFormat::f32:
            return std::unique_ptr<PointWriter>(
                std::make_unique<RawWriter<float>>(fd, std::move(name)));
        case FileFormat::f64:
            return std::unique_ptr<PointWriter>(
                std::make_unique<RawWriter<double>>(fd, std::move(name)));
        case FileFormat::las:
            return makeLasWriter(fd, std::move(name), layout);
        case FileFormat::pcd:
            return makePcdWriter(fd, std::move(name), layout);
    }
    return makeError(Errc::invalid_argument, "unknown format");
}

}  // namespace vqm::io
