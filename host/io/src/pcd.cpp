// PCD reader and writer (pcd.hpp). LZF by liblzf (Debian liblzf-dev), the library PCL's own
// lzf.cpp derives from.
#include "vqm/io/pcd.hpp"

#include <lzf.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <optional>

#include "byte_stream.hpp"
#include "formats.hpp"

namespace vqm::io {

using namespace detail;

namespace {

bool parseCount(std::string_view s, std::uint64_t& v) {
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    return ec == std::errc() && p == s.data() + s.size() && !s.empty();
}

// The ScalarType of a field's values; nullopt for the 8-byte integers (I8, U8).
std::optional<ScalarType> scalarOf(const PcdField& f) {
    if (f.type == 'F') return f.size == 4 ? ScalarType::float32 : ScalarType::float64;
    const bool s = f.type == 'I';
    switch (f.size) {
        case 1:
            return s ? ScalarType::int8 : ScalarType::uint8;
        case 2:
            return s ? ScalarType::int16 : ScalarType::uint16;
        case 4:
            return s ? ScalarType::int32 : ScalarType::uint32;
        default:
            return std::nullopt;
    }
}

// One value of f as text into dst (f.size bytes, little endian).
bool parseValue(std::string_view text, const PcdField& f, unsigned char* dst) {
    if (auto t = scalarOf(f)) return parseScalar(text, *t, dst);
    if (!text.empty() && text[0] == '+') text.remove_prefix(1);
    const char* end = text.data() + text.size();
    if (f.type == 'I') {
        std::int64_t v = 0;
        const auto [p, ec] = std::from_chars(text.data(), end, v);
        if (ec != std::errc() || p != end || text.empty()) return false;
        std::memcpy(dst, &v, 8);
    } else {
        std::uint64_t v = 0;
        const auto [p, ec] = std::from_chars(text.data(), end, v);
        if (ec != std::errc() || p != end || text.empty()) return false;
        std::memcpy(dst, &v, 8);
    }
    return true;
}

void formatValue(const unsigned char* p, const PcdField& f, std::string& out) {
    if (auto t = scalarOf(f)) return formatScalar(p, *t, out);
    char buf[32];
    std::to_chars_result r;
    if (f.type == 'I') {
        std::int64_t v;
        std::memcpy(&v, p, 8);
        r = std::to_chars(buf, buf + sizeof buf, v);
    } else {
        std::uint64_t v;
        std::memcpy(&v, p, 8);
        r = std::to_chars(buf, buf + sizeof buf, v);
    }
    out.append(buf, r.ptr);
}

// Which field a slot is: -1 an extra, 0..2 x y z, 3..5 the normal's components.
std::vector<int> fieldRoles(const PcdInfo& info, bool normals) {
    std::vector<int> roles(info.fields.size(), -1);
    for (int k = 0; k < 3; ++k) roles[static_cast<std::size_t>(info.xyz[k])] = k;
    if (normals)
        for (int k = 0; k < 3; ++k) roles[static_cast<std::size_t>(info.normal[k])] = 3 + k;
    return roles;
}

std::size_t extraBytes(const PcdInfo& info, const std::vector<int>& roles) {
    std::size_t n = 0;
    for (std::size_t f = 0; f < info.fields.size(); ++f)
        if (roles[f] < 0) n += info.fields[f].bytes();
    return n;
}

class PcdReader final : public FileReader {
  public:
    using FileReader::FileReader;

    // Reads the header up to its DATA line and checks it (and, for binary data, the file's size);
    // a binary_compressed cloud is read and uncompressed whole.
    Status open() {
        auto info = std::make_shared<PcdInfo>();
        Header h;
        if (auto s = readHeader(*info, h); !s) return s;
        if (auto s = checkCounts(*info, h); !s) return s;
        if (auto s = findCoordinates(*info); !s) return s;
        findNormals(*info);
        if (auto s = checkRecordSize(*info, *h.points); !s) return s;
        layout_.format = FileFormat::pcd;
        layout_.count = *h.points;
        layout_.pcd = info;
        info_ = info.get();
        roles_ = fieldRoles(*info_, layout_.normals);
        extraPerPoint_ = extraBytes(*info_, roles_);
        if (layout_.pcdEncoding == PcdEncoding::binary_compressed) return readCompressed();
        if (layout_.pcdEncoding == PcdEncoding::binary) return checkBinarySize(h.headerBytes);
        return {};
    }

    Status read(PointBatch& b, std::size_t maxPoints) override {
        b.clear();
        const std::uint64_t total = *layout_.count;
        const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(
            std::min<std::size_t>(
                maxPoints, std::max<std::size_t>(kMaxBatchExtraBytes / info_->recordSize, 1)),
            total - done_));
        b.xyz.resize(3 * n);
        if (layout_.normals) b.normals.resize(3 * n);
        b.extra.resize(n * extraPerPoint_);
        if (extraPerPoint_ != 0) b.extraEnd.resize(n);
        record_.resize(info_->recordSize);
        for (std::size_t i = 0; i < n; ++i) {
            const std::uint64_t index = done_ + i;
            if (auto s = load(index); !s) return s;
            // Split the record into coordinates, normals and extras.
            const unsigned char* p = record_.data();
            unsigned char* ex = b.extra.data() + i * extraPerPoint_;
            for (std::size_t f = 0; f < info_->fields.size(); ++f) {
                const PcdField& fd = info_->fields[f];
                const int role = roles_[f];
                if (role < 0) {
                    std::memcpy(ex, p, fd.bytes());
                    ex += fd.bytes();
                } else {
                    const double v = loadScalar(p, *scalarOf(fd));
                    if (role < 3)
                        b.xyz[3 * i + role] = v;
                    else
                        b.normals[3 * i + role - 3] = v;
                }
                p += fd.bytes();
            }
            if (extraPerPoint_ != 0) b.extraEnd[i] = (i + 1) * extraPerPoint_;
        }
        done_ += n;
        b.end = done_ == total;
        return {};
    }

    Status finish() override {
        if (done_ != *layout_.count)
            return makeError(Errc::invalid_argument,
                             in_.name() + ": finished before its last point");
        if (layout_.pcdEncoding == PcdEncoding::binary_compressed) return {};  // padding allowed
        return in_.expectEnd(layout_.pcdEncoding == PcdEncoding::ascii,
                             "data after the last point (the header's POINTS disagrees with the "
                             "data)");
    }

  private:
    using Words = std::vector<std::string_view>;
    // Where the header is, as it is read, and what it has said so far beyond PcdInfo.
    struct Header {
        std::size_t lineNo = 0, headerBytes = 0;
        std::vector<std::string> seen;  // the keywords given
        std::optional<std::uint64_t> points;
        bool widthSeen = false, dataSeen = false;
    };

    Error bad(const Header& h, const std::string& what) const {
        return makeError(Errc::parse, in_.name() + ": PCD header line " + std::to_string(h.lineNo) +
                                          ": " + what);
    }
    Error fail(Errc c, const std::string& what) const {
        return makeError(c, in_.name() + ": " + what);
    }

    // The header's lines up to DATA (at most 1 MiB); every line but DATA kept in headerLines.
    Status readHeader(PcdInfo& info, Header& h) {
        std::string line;
        while (!h.dataSeen) {
            std::string_view l;
            auto more = in_.line(l);
            if (!more) return more.error();
            ++h.lineNo;
            if (!*more) return fail(Errc::parse, "the PCD header has no DATA line");
            h.headerBytes += l.size() + 1;
            if (h.headerBytes > (std::size_t(1) << 20))
                return fail(Errc::parse, "a PCD header longer than 1 MiB");
            line.assign(l);
            const Words w = words(line, " \t\r");
            if (w.empty() || w[0][0] == '#') {  // comments and blank lines kept
                info.headerLines.push_back(line);
                continue;
            }
            const std::string key(w[0]);
            if (std::find(h.seen.begin(), h.seen.end(), key) != h.seen.end())
                return bad(h, key + " given twice");
            h.seen.push_back(key);
            if (auto s = headerLine(info, h, key, Words(w.begin() + 1, w.end())); !s) return s;
            if (!h.dataSeen) info.headerLines.push_back(line);
        }
        return {};
    }

    // One line's values, by its keyword.
    Status headerLine(PcdInfo& info, Header& h, const std::string& key, const Words& values) {
        if (key == "VERSION" || key == "VIEWPOINT") {
            if (key == "VIEWPOINT" && values.size() != 7)
                return bad(h, "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
            return {};
        }
        if (key == "FIELDS") {
            if (values.empty()) return bad(h, "FIELDS names no field");
            for (auto v : values) info.fields.push_back(PcdField{std::string(v), 'F', 4, 1});
            return {};
        }
        if (key == "SIZE" || key == "TYPE" || key == "COUNT")
            return fieldLine(info, h, key, values);
        if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS")
            return countLine(info, h, key, values);
        if (key == "DATA") return dataLine(h, values);
        return bad(h, "unknown keyword '" + key.substr(0, 20) + "'");
    }

    // SIZE, TYPE or COUNT: one value a field.
    Status fieldLine(PcdInfo& info, const Header& h, const std::string& key, const Words& values) {
        if (info.fields.empty()) return bad(h, key + " before FIELDS");
        if (values.size() != info.fields.size())
            return bad(h, key + " gives " + std::to_string(values.size()) + " values for " +
                              std::to_string(info.fields.size()) + " fields");
        for (std::size_t f = 0; f < values.size(); ++f) {
            PcdField& fd = info.fields[f];
            std::uint64_t n = 0;
            if (key == "TYPE") {
                if (values[f].size() != 1 ||
                    std::string_view("IUF").find(values[f][0]) == std::string_view::npos)
                    return bad(
                        h, "TYPE '" + std::string(values[f].substr(0, 8)) + "' is not I, U or F");
                fd.type = values[f][0];
            } else if (!parseCount(values[f], n) ||
                       (key == "SIZE" ? (n != 1 && n != 2 && n != 4 && n != 8)
                                      : (n == 0 || n > 1000000))) {
                return bad(h, key + " '" + std::string(values[f].substr(0, 12)) + "' is not a " +
                                  (key == "SIZE" ? "size (1, 2, 4 or 8)" : "count"));
            } else if (key == "SIZE") {
                fd.size = static_cast<unsigned>(n);
            } else {
                fd.count = static_cast<std::uint32_t>(n);
            }
        }
        return {};
    }

    // WIDTH, HEIGHT or POINTS: one count.
    Status countLine(PcdInfo& info, Header& h, const std::string& key, const Words& values) {
        std::uint64_t n = 0;
        if (values.size() != 1 || !parseCount(values[0], n) || n > (std::uint64_t(1) << 40))
            return bad(h, key + " needs one count");
        if (key == "WIDTH") {
            info.width = n;
            h.widthSeen = true;
        } else if (key == "HEIGHT") {
            info.height = n;
        } else {
            h.points = n;
        }
        return {};
    }

    // DATA ascii|binary|binary_compressed, the header's last line.
    Status dataLine(Header& h, const Words& values) {
        if (values.size() != 1) return bad(h, "expected DATA ascii|binary|binary_compressed");
        for (const PcdEncoding e :
             {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed})
            if (values[0] == pcdEncodingName(e)) {
                layout_.pcdEncoding = e;
                h.dataSeen = true;
                return {};
            }
        return bad(h, "DATA '" + std::string(values[0].substr(0, 20)) +
                          "' is not ascii, binary or binary_compressed");
    }

    // The header's lines that must be there, float sizes, and POINTS = WIDTH x HEIGHT (POINTS
    // is set from them when the header has none).
    Status checkCounts(const PcdInfo& info, Header& h) const {
        if (info.fields.empty()) return fail(Errc::parse, "the PCD header has no FIELDS line");
        if (!h.widthSeen) return fail(Errc::parse, "the PCD header has no WIDTH line");
        for (const auto& f : info.fields)
            if (f.type == 'F' && f.size != 4 && f.size != 8)
                return fail(Errc::parse, "field '" + f.name + "' is TYPE F of size " +
                                             std::to_string(f.size) + " (4 or 8)");
        if (info.height != 0 && info.width > (std::uint64_t(1) << 40) / info.height)
            return fail(Errc::parse, "WIDTH x HEIGHT is more than 2^40 points");
        const std::uint64_t wh = info.width * info.height;
        if (!h.points) h.points = wh;
        if (*h.points != wh)
            return fail(Errc::parse, "POINTS " + std::to_string(*h.points) +
                                         " is not WIDTH x HEIGHT " + std::to_string(info.width) +
                                         " x " + std::to_string(info.height));
        return {};
    }

    // The field named n, or -1.
    static int fieldIndex(const PcdInfo& info, const char* n) {
        for (std::size_t f = 0; f < info.fields.size(); ++f)
            if (info.fields[f].name == n) return static_cast<int>(f);
        return -1;
    }

    // x y z: TYPE F, COUNT 1, one SIZE.
    Status findCoordinates(PcdInfo& info) {
        const char* xyz[3] = {"x", "y", "z"};
        for (int k = 0; k < 3; ++k) {
            const int f = fieldIndex(info, xyz[k]);
            if (f < 0) return fail(Errc::parse, "the PCD file has no field " + std::string(xyz[k]));
            const PcdField& fd = info.fields[static_cast<std::size_t>(f)];
            if (fd.type != 'F' || fd.count != 1)
                return fail(Errc::unsupported,
                            std::string("field ") + xyz[k] + " must be TYPE F with COUNT 1");
            if (k > 0 && fd.size != info.fields[static_cast<std::size_t>(info.xyz[0])].size)
                return fail(Errc::unsupported, "fields x, y and z must have one SIZE");
            info.xyz[k] = f;
        }
        layout_.coordType = info.fields[static_cast<std::size_t>(info.xyz[0])].size == 4
                                ? ScalarType::float32
                                : ScalarType::float64;
        return {};
    }

    // normal_x normal_y normal_z, when all three are TYPE F with COUNT 1; otherwise extras.
    void findNormals(PcdInfo& info) {
        const char* nxyz[3] = {"normal_x", "normal_y", "normal_z"};
        layout_.normals = true;
        for (int k = 0; k < 3; ++k) {
            const int f = fieldIndex(info, nxyz[k]);
            if (f < 0 || info.fields[static_cast<std::size_t>(f)].type != 'F' ||
                info.fields[static_cast<std::size_t>(f)].count != 1) {
                layout_.normals = false;
                break;
            }
            info.normal[k] = f;
        }
        if (!layout_.normals) std::fill(info.normal, info.normal + 3, -1);
    }

    // The record's size, bounded, and the points' bytes within any file.
    Status checkRecordSize(PcdInfo& info, std::uint64_t points) const {
        for (const auto& f : info.fields) info.recordSize += f.bytes();
        if (info.recordSize > (std::size_t(16) << 20))
            return fail(Errc::unsupported, "a point of " + std::to_string(info.recordSize) +
                                               " bytes (more than 16 MiB)");
        if (points > (std::uint64_t(1) << 62) / info.recordSize)
            return fail(Errc::parse, "POINTS x the point's bytes is beyond any file");
        return {};
    }

    // DATA binary in a regular file: the points fit in what follows the header.
    Status checkBinarySize(std::size_t headerBytes) const {
        const auto size = regularFileSize(fd_);
        const std::uint64_t points = *layout_.count;
        if (size && points != 0 &&
            (*size < headerBytes || (*size - headerBytes) / points < info_->recordSize))
            return fail(Errc::parse,
                        std::to_string(points) + " points of " + std::to_string(info_->recordSize) +
                            " bytes do not fit in the file's " + std::to_string(*size) +
                            " bytes (truncated, or the header's counts are wrong)");
        return {};
    }

    Error truncated(std::uint64_t index) const {
        return makeError(Errc::parse, in_.name() + ": the file ends inside point " +
                                          std::to_string(index) + " of " +
                                          std::to_string(*layout_.count) +
                                          " (truncated, or the header's POINTS is wrong)");
    }

    // Point `index` into record_, in the binary record layout.
    Status load(std::uint64_t index) {
        if (layout_.pcdEncoding == PcdEncoding::binary) {
            auto got = in_.read(record_.data(), record_.size());
            if (!got) return got.error();
            if (*got < record_.size()) return truncated(index);
            return {};
        }
        if (layout_.pcdEncoding == PcdEncoding::binary_compressed) {
            // Field f of all points is stored at n x (the bytes of the fields before it).
            const std::uint64_t n = *layout_.count;
            std::size_t at = 0, base = 0;
            for (const auto& f : info_->fields) {
                std::memcpy(record_.data() + at, unpacked_.data() + base * n + index * f.bytes(),
                            f.bytes());
                at += f.bytes();
                base += f.bytes();
            }
            return {};
        }
        unsigned char* p = record_.data();
        for (const auto& f : info_->fields) {
            for (std::uint32_t c = 0; c < f.count; ++c) {
                auto tok = in_.token();
                if (!tok) return tok.error();
                if (tok->empty()) return truncated(index);
                if (!parseValue(*tok, f, p))
                    return makeError(Errc::parse, in_.name() + ": point " + std::to_string(index) +
                                                      ": field '" + f.name + "': '" +
                                                      std::string(tok->substr(0, 40)) +
                                                      "' is not a " + f.type +
                                                      std::to_string(f.size) + " value");
                p += f.size;
            }
        }
        return {};
    }

    // The whole LZF block, checked against the header and the file, uncompressed.
    Status readCompressed() {
        const std::string& name = in_.name();
        std::uint32_t sizes[2];
        auto got = in_.read(sizes, sizeof sizes);
        if (!got) return got.error();
        if (*got < sizeof sizes)
            return makeError(Errc::parse, name +
                                              ": the file ends before the binary_compressed "
                                              "sizes (truncated)");
        const std::uint64_t packed = sizes[0], size = sizes[1];
        const std::uint64_t want = *layout_.count * info_->recordSize;
        if (size != want)
            return makeError(Errc::parse, name + ": the uncompressed size " + std::to_string(size) +
                                              " is not POINTS x the " +
                                              std::to_string(info_->recordSize) + "-byte record, " +
                                              std::to_string(want));
        // LZF expands at most 264 bytes from 3: a larger claim is a lie, not data.
        if (size > packed * 88 + 64)
            return makeError(Errc::parse, name + ": " + std::to_string(packed) +
                                              " compressed bytes cannot hold " +
                                              std::to_string(size));
        if (const auto fileSize = regularFileSize(fd_); fileSize && packed > *fileSize)
            return makeError(Errc::parse, name + ": " + std::to_string(packed) +
                                              " compressed bytes do not fit in the file (" +
                                              std::to_string(*fileSize) + " bytes; truncated?)");
        std::vector<unsigned char> lzf(static_cast<std::size_t>(packed));
        got = in_.read(lzf.data(), lzf.size());
        if (!got) return got.error();
        if (*got < lzf.size())
            return makeError(Errc::parse, name + ": the file ends inside the compressed data (" +
                                              std::to_string(*got) + " of " +
                                              std::to_string(packed) + " bytes; truncated)");
        unpacked_.resize(static_cast<std::size_t>(size));
        if (size != 0 && ::lzf_decompress(lzf.data(), static_cast<unsigned>(packed),
                                          unpacked_.data(), static_cast<unsigned>(size)) != size)
            return makeError(Errc::parse, name + ": the LZF data does not decompress to " +
                                              std::to_string(size) + " bytes (corrupt)");
        return {};
    }

    const PcdInfo* info_ = nullptr;
    std::vector<int> roles_;
    std::size_t extraPerPoint_ = 0;
    std::vector<unsigned char> record_, unpacked_;
    std::uint64_t done_ = 0;
};

class PcdWriter final : public PointWriter {
  public:
    PcdWriter(int fd, std::string name, const PointLayout& layout)
        : out_(fd, std::move(name)),
          info_(*layout.pcd),
          encoding_(layout.pcdEncoding),
          count_(layout.count.value_or(0)) {
        roles_ = fieldRoles(info_, layout.normals);
        extraPerPoint_ = extraBytes(info_, roles_);
    }

    Status begin() override {
        std::string h;
        for (const auto& l : info_.headerLines) h += l + "\n";
        h += std::string("DATA ") + pcdEncodingName(encoding_) + "\n";
        if (encoding_ == PcdEncoding::binary_compressed) {
            if (count_ * info_.recordSize > 0xFFFFFFFFu)
                return makeError(Errc::unsupported, out_.name() +
                                                        ": binary_compressed holds at most 4 GiB "
                                                        "uncompressed (write pcd-binary)");
            packed_.resize(static_cast<std::size_t>(count_ * info_.recordSize));
        }
        return out_.put(h);
    }

    Status write(const PointBatch& b, bool) override {
        std::string text;
        record_.resize(info_.recordSize);
        for (std::size_t i = 0; i < b.size(); ++i) {
            const unsigned char* ex = b.extra.data() + i * extraPerPoint_;
            unsigned char* p = record_.data();
            for (std::size_t f = 0; f < info_.fields.size(); ++f) {
                const PcdField& fd = info_.fields[f];
                const int role = roles_[f];
                if (role < 0) {
                    std::memcpy(p, ex, fd.bytes());
                    ex += fd.bytes();
                } else {
                    const double v = role < 3 ? (b.xyz.empty() ? double(b.xyzFloat[3 * i + role])
                                                               : b.xyz[3 * i + role])
                                              : b.normals[3 * i + role - 3];
                    storeScalar(v, *scalarOf(fd), p);
                }
                p += fd.bytes();
            }
            if (encoding_ == PcdEncoding::binary) {
                if (auto s = out_.put(record_.data(), record_.size()); !s) return s;
            } else if (encoding_ == PcdEncoding::binary_compressed) {
                if (points_ + i >= count_)
                    return makeError(Errc::invalid_argument,
                                     out_.name() + ": more points than the header's POINTS");
                std::size_t at = 0, base = 0;
                for (const auto& fd : info_.fields) {
                    std::memcpy(packed_.data() + base * count_ + (points_ + i) * fd.bytes(),
                                record_.data() + at, fd.bytes());
                    at += fd.bytes();
                    base += fd.bytes();
                }
            } else {
                const unsigned char* q = record_.data();
                bool first = true;
                for (const auto& fd : info_.fields)
                    for (std::uint32_t c = 0; c < fd.count; ++c) {
                        if (!first) text += ' ';
                        first = false;
                        formatValue(q, fd, text);
                        q += fd.size;
                    }
                text += '\n';
                if (text.size() > 65536) {
                    if (auto s = out_.put(text); !s) return s;
                    text.clear();
                }
            }
        }
        points_ += b.size();
        return out_.put(text);
    }

    Status finish(std::uint64_t points) override {
        if (points != count_)
            return makeError(Errc::invalid_argument, out_.name() + ": " + std::to_string(points) +
                                                         " points written where the header says " +
                                                         std::to_string(count_));
        if (encoding_ == PcdEncoding::binary_compressed) {
            // LZF output can exceed its input by 1 byte in 32 (incompressible data).
            std::vector<unsigned char> lzf(packed_.size() + packed_.size() / 16 + 64);
            const unsigned n =
                packed_.empty()
                    ? 0u
                    : ::lzf_compress(packed_.data(), static_cast<unsigned>(packed_.size()),
                                     lzf.data(), static_cast<unsigned>(lzf.size()));
            if (n == 0 && !packed_.empty())
                return makeError(Errc::io, out_.name() + ": LZF compression failed");
            const std::uint32_t sizes[2] = {n, static_cast<std::uint32_t>(packed_.size())};
            if (auto s = out_.put(sizes, sizeof sizes); !s) return s;
            if (auto s = out_.put(lzf.data(), n); !s) return s;
        }
        return out_.flush();
    }

  private:
    ByteWriter out_;
    PcdInfo info_;
    PcdEncoding encoding_;
    std::uint64_t count_;
    std::vector<int> roles_;
    std::size_t extraPerPoint_ = 0;
    std::vector<unsigned char> record_, packed_;
    std::uint64_t points_ = 0;
};

}  // namespace

namespace detail {

Result<std::unique_ptr<PointReader>> openPcdReader(int fd, std::string name) {
    return openedReader(std::make_unique<PcdReader>(fd, std::move(name)));
}

std::unique_ptr<PointWriter> makePcdWriter(int fd, std::string name, const PointLayout& layout) {
    return std::make_unique<PcdWriter>(fd, std::move(name), layout);
}

Result<PointLayout> pcdOutputLayout(const PointLayout& in, FileSpec out) {
    if (in.format != FileFormat::pcd)
        return makeError(Errc::unsupported,
                         std::string("PCD is written from PCD only (the input is ") +
                             formatName(in.format, in.encoding) + ")");
    PointLayout l = in;
    l.pcd = std::make_shared<PcdInfo>(*in.pcd);
    if (out.encodingGiven) l.pcdEncoding = out.pcdEncoding;
    return l;
}

}  // namespace detail

}  // namespace vqm::io
