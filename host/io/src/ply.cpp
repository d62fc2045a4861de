// PLY reader and writer (point_file.hpp): ascii, binary_little_endian and binary_big_endian,
// every element and property kept.
#include <charconv>
#include <cstring>
#include <optional>

#include "byte_stream.hpp"
#include "formats.hpp"

namespace vqm::io {

using namespace detail;

namespace {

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

constexpr PlyEncoding kEncodings[] = {PlyEncoding::ascii, PlyEncoding::binary_little_endian,
                                      PlyEncoding::binary_big_endian};

// The encoding's word on the header's format line.
const char* encodingKeyword(PlyEncoding e) {
    return e == PlyEncoding::ascii                  ? "ascii"
           : e == PlyEncoding::binary_little_endian ? "binary_little_endian"
                                                    : "binary_big_endian";
}

class PlyReader final : public FileReader {
  public:
    using FileReader::FileReader;

    // Reads the header (its lines up to end_header), then finds x y z and the normals among the
    // vertex element's properties.
    Status open() {
        layout_.format = FileFormat::ply;
        if (auto s = readHeader(); !s) return s;
        if (auto s = findCoordinates(); !s) return s;
        findNormals();
        layout_.count = layout_.elements[layout_.vertexElement].count;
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
        return in_.expectEnd(layout_.encoding == PlyEncoding::ascii,
                             "data after the last element (the header's counts disagree with the "
                             "data)");
    }

  private:
    // Where the header is, as it is read: the line being read and what has been seen so far.
    struct Header {
        std::size_t lineNo = 0;
        bool formatSeen = false, vertexSeen = false, ended = false;
    };
    using Words = std::vector<std::string_view>;

    Error headerError(const Header& h, const std::string& what) const {
        return makeError(Errc::parse, in_.name() + ": PLY header line " + std::to_string(h.lineNo) +
                                          ": " + what);
    }

    // The header's lines, from "ply" to end_header (at most 1 MiB), into layout_.
    Status readHeader() {
        Header h;
        std::size_t headerBytes = 0;
        std::string_view line;
        while (!h.ended) {
            auto more = in_.line(line);
            if (!more) return more.error();
            ++h.lineNo;
            if (!*more)
                return makeError(Errc::parse, in_.name() + ": the PLY header has no end_header");
            headerBytes += line.size() + 1;
            if (headerBytes > (std::size_t(1) << 20))
                return makeError(Errc::parse, in_.name() + ": a PLY header longer than 1 MiB");
            if (h.lineNo == 1) {
                if (line != "ply")
                    return makeError(Errc::parse, in_.name() + ": not a PLY file (no 'ply' line)");
                continue;
            }
            const Words w = words(line, " \t");
            if (w.empty()) continue;
            if (auto s = headerLine(h, line, w); !s) return s;
        }
        if (!h.formatSeen)
            return makeError(Errc::parse, in_.name() + ": the PLY header has no format line");
        if (!h.vertexSeen)
            return makeError(Errc::parse, in_.name() + ": the PLY file has no vertex element");
        return {};
    }

    // One line after "ply", by its keyword.
    Status headerLine(Header& h, std::string_view line, const Words& w) {
        if (w[0] == "comment" || w[0] == "obj_info") {
            layout_.headerLines.emplace_back(line);
            return {};
        }
        if (w[0] == "format") return formatLine(h, w);
        if (w[0] == "element") return elementLine(h, w);
        if (w[0] == "property") return propertyLine(h, w);
        if (w[0] == "end_header") {
            h.ended = true;
            return {};
        }
        return headerError(h, "unknown keyword '" + clip(w[0]) + "'");
    }

    // format ENCODING 1.0
    Status formatLine(Header& h, const Words& w) {
        if (h.formatSeen) return headerError(h, "format given twice");
        if (w.size() != 3 || w[2] != "1.0") return headerError(h, "expected 'format ENCODING 1.0'");
        h.formatSeen = true;
        for (const PlyEncoding e : kEncodings)
            if (w[1] == encodingKeyword(e)) {
                layout_.encoding = e;
                return {};
            }
        return headerError(h, "unknown format '" + clip(w[1]) + "'");
    }

    // element NAME COUNT
    Status elementLine(Header& h, const Words& w) {
        if (w.size() != 3) return headerError(h, "expected 'element NAME COUNT'");
        PlyElement e;
        e.name = std::string(w[1]);
        const auto [p, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
        if (ec != std::errc() || p != w[2].data() + w[2].size())
            return headerError(h, "element count '" + clip(w[2]) + "' is not a count");
        if (e.name == "vertex") {
            if (h.vertexSeen) return headerError(h, "a second vertex element");
            h.vertexSeen = true;
            layout_.vertexElement = layout_.elements.size();
        }
        layout_.elements.push_back(std::move(e));
        return {};
    }

    // property TYPE NAME, or property list COUNT ITEM NAME, of the last element.
    Status propertyLine(const Header& h, const Words& w) {
        if (layout_.elements.empty()) return headerError(h, "a property before any element");
        auto badType = [&](std::string_view t) {
            return headerError(h, "unknown property type '" + clip(t) + "'");
        };
        PlyProperty prop;
        if (w.size() == 5 && w[1] == "list") {
            const auto ct = parseType(w[2]), it = parseType(w[3]);
            if (!ct) return badType(w[2]);
            if (!it) return badType(w[3]);
            if (*ct == ScalarType::float32 || *ct == ScalarType::float64)
                return headerError(h, "a list count of type " + std::string(w[2]));
            prop.list = true;
            prop.countType = *ct;
            prop.type = *it;
            prop.name = std::string(w[4]);
        } else if (w.size() == 3) {
            const auto t = parseType(w[1]);
            if (!t) return badType(w[1]);
            prop.type = *t;
            prop.name = std::string(w[2]);
        } else {
            return headerError(h,
                               "expected 'property TYPE NAME' or 'property list COUNT ITEM NAME'");
        }
        for (const auto& other : layout_.elements.back().properties)
            if (other.name == prop.name)
                return headerError(h, "property '" + clip(prop.name) + "' given twice");
        layout_.elements.back().properties.push_back(std::move(prop));
        return {};
    }

    // The vertex property named n, if any.
    std::optional<std::size_t> vertexProperty(const char* n) const {
        const PlyElement& v = layout_.elements[layout_.vertexElement];
        for (std::size_t i = 0; i < v.properties.size(); ++i)
            if (v.properties[i].name == n) return i;
        return std::nullopt;
    }

    // x y z: scalars of one floating type.
    Status findCoordinates() {
        const PlyElement& v = layout_.elements[layout_.vertexElement];
        const char* xyz[3] = {"x", "y", "z"};
        for (int k = 0; k < 3; ++k) {
            const auto i = vertexProperty(xyz[k]);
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
        return {};
    }

    // nx ny nz, when all three are floating scalars; otherwise they are extras.
    void findNormals() {
        const PlyElement& v = layout_.elements[layout_.vertexElement];
        const char* nxyz[3] = {"nx", "ny", "nz"};
        layout_.normals = true;
        for (int k = 0; k < 3; ++k) {
            const auto i = vertexProperty(nxyz[k]);
            if (!i || v.properties[*i].list ||
                (v.properties[*i].type != ScalarType::float32 &&
                 v.properties[*i].type != ScalarType::float64)) {
                layout_.normals = false;
                break;
            }
            layout_.normalIndex[k] = *i;
        }
    }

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
        h += encodingKeyword(layout_.encoding);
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

}  // namespace

namespace detail {

std::vector<int> vertexRoles(const PointLayout& l) {
    std::vector<int> roles(l.elements[l.vertexElement].properties.size(), -1);
    for (int k = 0; k < 3; ++k) roles[l.xyzIndex[k]] = k;
    if (l.normals)
        for (int k = 0; k < 3; ++k) roles[l.normalIndex[k]] = 3 + k;
    return roles;
}

Result<std::unique_ptr<PointReader>> openPlyReader(int fd, std::string name) {
    return openedReader(std::make_unique<PlyReader>(fd, std::move(name)));
}

std::unique_ptr<PointWriter> makePlyWriter(int fd, std::string name, const PointLayout& layout,
                                           const PointLayout& source) {
    return std::make_unique<PlyWriter>(fd, std::move(name), layout, source);
}

}  // namespace detail

}  // namespace vqm::io
