// LAS 1.0-1.4 reader and writer (las.hpp). Hand-written: Debian 12 packages no LAS library.
#include "vqm/io/las.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "byte_stream.hpp"
#include "formats.hpp"

namespace vqm::io {

using namespace detail;

namespace {

// Public header block offsets (LAS 1.4 R15, table 3; 1.2 and 1.3 are its prefixes).
constexpr std::size_t kVersionMinor = 25, kHeaderSize = 94, kPointOffset = 96, kVlrCount = 100,
                      kFormat = 104, kRecordLength = 105, kLegacyCount = 107, kScale = 131,
                      kOffset = 155, kBounds = 179, kWaveformStart = 227, kEvlrStart = 235,
                      kEvlrCount = 243, kCount64 = 247;
constexpr std::size_t kVlrHeader = 54, kEvlrHeader = 60;

std::string userId(const unsigned char* p) {  // 16 bytes, NUL padded
    std::size_t n = 0;
    while (n < 16 && p[n] != 0) ++n;
    return std::string(reinterpret_cast<const char*>(p), n);
}

// A coordinate system record (LAS 1.4 R15, 2.5: LASF_Projection).
void noteRecord(LasInfo& info, const std::string& user, std::uint16_t id) {
    if (user != "LASF_Projection") return;
    const char* what = id == 34735   ? "GeoTIFF GeoKeyDirectory (34735)"
                       : id == 34736 ? "GeoTIFF double params (34736)"
                       : id == 34737 ? "GeoTIFF ASCII params (34737)"
                       : id == 2111  ? "OGC math transform WKT (2111)"
                       : id == 2112  ? "OGC coordinate system WKT (2112)"
                                     : nullptr;
    if (what == nullptr) return;
    if (!info.coordinateSystem) info.coordinateSystemWhat = what;
    info.coordinateSystem = true;
}

Error lazError(const std::string& name) {
    return makeError(Errc::unsupported, name +
                                            ": LAZ (compressed LAS) is not supported: decompress "
                                            "it to LAS first (laszip -i IN.laz -o IN.las)");
}

class LasReader final : public FileReader {
  public:
    using FileReader::FileReader;

    // Reads the public header and the VLRs and checks them, and the EVLRs, against the file.
    Status open() {
        auto info = std::make_shared<LasInfo>();
        Header h;
        h.fileSize = regularFileSize(fd_);
        if (auto s = checkHeader(*info, h); !s) return s;
        if (auto s = readScaleAndOffset(*info); !s) return s;
        if (auto s = readCounts(*info, h); !s) return s;
        if (auto s = checkAgainstFile(*info, h); !s) return s;
        if (auto s = readVlrs(*info, h); !s) return s;
        if (auto s = checkEvlrs(*info, h); !s) return s;
        layout_.format = FileFormat::las;
        layout_.coordType = ScalarType::float64;
        layout_.count = info->count;
        layout_.elements = {PlyElement{"point", info->count, {}},
                            PlyElement{"trailer", h.fileSize ? *h.fileSize - h.pointsEnd : 0, {}}};
        layout_.vertexElement = 0;
        layout_.las = info;
        info_ = info.get();
        return {};
    }

    Status read(PointBatch& b, std::size_t maxPoints) override {
        b.clear();
        const std::size_t rl = info_->recordLength;
        std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(
            std::min<std::size_t>(maxPoints, kMaxBatchExtraBytes / rl), info_->count - done_));
        buf_.resize(n * rl);
        auto got = in_.read(buf_.data(), buf_.size());
        if (!got) return got.error();
        if (*got < buf_.size())
            return makeError(Errc::parse, in_.name() + ": the file ends inside point record " +
                                              std::to_string(done_ + *got / rl) + " of " +
                                              std::to_string(info_->count) + " (truncated)");
        b.xyz.resize(3 * n);
        b.extra.resize(n * (rl - 12));
        b.extraEnd.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            const unsigned char* p = buf_.data() + i * rl;
            for (int k = 0; k < 3; ++k)
                b.xyz[3 * i + k] =
                    double(loadAs<std::int32_t>(p + 4 * k)) * info_->scale[k] + info_->offset[k];
            std::memcpy(b.extra.data() + i * (rl - 12), p + 12, rl - 12);
            b.extraEnd[i] = (i + 1) * (rl - 12);
        }
        done_ += n;
        b.end = done_ == info_->count;
        return {};
    }

    Status readRecords(std::size_t e, std::vector<unsigned char>& out, std::size_t maxRecords,
                       std::size_t& got) override {
        got = 0;
        if (e != 1 || done_ != info_->count)
            return makeError(Errc::invalid_argument,
                             in_.name() + ": the bytes after the points are read after them");
        const std::size_t at = out.size();
        out.resize(at + std::min(maxRecords, kBlock));
        auto r = in_.read(out.data() + at, out.size() - at);
        if (!r) return r.error();
        out.resize(at + *r);
        got = *r;
        return {};
    }

    Status finish() override {
        if (done_ != info_->count)
            return makeError(Errc::invalid_argument,
                             in_.name() + ": finished before its last point");
        return {};
    }

  private:
    // What open() learns of the file on the way, beyond LasInfo.
    struct Header {
        std::optional<std::uint64_t> fileSize;  // a regular file's; none for a pipe
        std::size_t size = 0;                   // the public header's declared size
        std::uint32_t vlrCount = 0;
        std::uint64_t evlrStart = 0;
        std::uint32_t evlrCount = 0;
        std::uint64_t pointsEnd = 0;  // the offset of the first byte after the point records
    };

    Error bad(const std::string& what) const {
        return makeError(Errc::parse, in_.name() + ": " + what);
    }

    // The first 227 bytes (LAS 1.0's header), not consumed: signature, version, point format,
    // header size, record length and offset to point data.
    Status checkHeader(LasInfo& info, Header& hd) {
        const std::string& name = in_.name();
        auto got = in_.want(227);
        if (!got) return got.error();
        if (*got < 4 || std::memcmp(in_.data(), "LASF", 4) != 0)
            return bad("not a LAS file (no 'LASF' signature)");
        if (*got < 227)
            return bad("the file ends inside the LAS header (" + std::to_string(*got) +
                       " of 227 bytes; truncated)");
        const unsigned char* h = in_.data();
        const unsigned major = h[24], minor = h[kVersionMinor];
        if (major != 1 || minor > 4)
            return makeError(Errc::unsupported, name + ": LAS " + std::to_string(major) + "." +
                                                    std::to_string(minor) +
                                                    " is not supported (1.0 to 1.4)");
        const unsigned formatByte = h[kFormat];
        if ((formatByte & 0xC0) != 0) return lazError(name);
        hd.size = loadAs<std::uint16_t>(h + kHeaderSize);
        const std::size_t minHeader = minor >= 4 ? 375 : minor == 3 ? 235 : 227;
        if (hd.size < minHeader)
            return bad("header size " + std::to_string(hd.size) + " is smaller than LAS 1." +
                       std::to_string(minor) + "'s " + std::to_string(minHeader) + " bytes");
        info.versionMinor = minor;
        info.pointFormat = formatByte & 0x3F;
        info.recordLength = loadAs<std::uint16_t>(h + kRecordLength);
        info.pointOffset = loadAs<std::uint32_t>(h + kPointOffset);
        hd.vlrCount = loadAs<std::uint32_t>(h + kVlrCount);
        const unsigned f = info.pointFormat;
        if (f > 10)
            return makeError(Errc::unsupported, name + ": point data record format " +
                                                    std::to_string(f) +
                                                    " is not a LAS format (0 to 10)");
        const unsigned needMinor = f >= 6 ? 4 : f >= 4 ? 3 : 0;
        if (minor < needMinor)
            return bad("point data record format " + std::to_string(f) + " needs LAS 1." +
                       std::to_string(needMinor) + ", the header says 1." + std::to_string(minor));
        if (info.recordLength < lasMinimumRecordLength(f))
            return bad("point record length " + std::to_string(info.recordLength) +
                       " is shorter than format " + std::to_string(f) + "'s " +
                       std::to_string(lasMinimumRecordLength(f)) + " bytes");
        if (info.pointOffset < hd.size)
            return bad("offset to point data " + std::to_string(info.pointOffset) +
                       " is inside the " + std::to_string(hd.size) + "-byte header");
        return {};
    }

    // Scale factors, offsets and the bounding box from the header checkHeader made available.
    Status readScaleAndOffset(LasInfo& info) {
        const unsigned char* h = in_.data();
        for (int k = 0; k < 3; ++k) {
            info.scale[k] = loadAs<double>(h + kScale + 8 * k);
            info.offset[k] = loadAs<double>(h + kOffset + 8 * k);
            if (!std::isfinite(info.scale[k]) || info.scale[k] == 0.0 ||
                !std::isfinite(info.offset[k]))
                return bad("scale factor or offset " + std::to_string(k) +
                           " is zero or not finite");
            // Every int32 must decode to a finite double (else it could not be written back).
            if (!std::isfinite(std::abs(info.scale[k]) * 2147483648.0 + std::abs(info.offset[k])))
                return bad("scale factor " + std::to_string(k) + " times int32 overflows a double");
            info.bounds[3 + k] = loadAs<double>(h + kBounds + 16 * k);  // max
            info.bounds[k] = loadAs<double>(h + kBounds + 16 * k + 8);  // min
        }
        return {};
    }

    // The header, whole (a header larger than the standard's keeps its extra bytes), and its
    // point counts and (1.4) EVLR fields.
    Status readCounts(LasInfo& info, Header& hd) {
        info.header.resize(hd.size);
        if (auto r = in_.read(info.header.data(), hd.size); !r || *r < hd.size)
            return r ? bad("the file ends inside the LAS header (truncated)") : r.error();
        const unsigned char* h = info.header.data();
        const std::uint64_t legacy = loadAs<std::uint32_t>(h + kLegacyCount);
        info.count = legacy;
        if (info.versionMinor >= 4) {
            const std::uint64_t n64 = loadAs<std::uint64_t>(h + kCount64);
            if (n64 != 0 && legacy != 0 && n64 != legacy)
                return bad("the legacy point count " + std::to_string(legacy) +
                           " and the 64-bit count " + std::to_string(n64) + " disagree");
            if (n64 != 0) info.count = n64;
            hd.evlrStart = loadAs<std::uint64_t>(h + kEvlrStart);
            hd.evlrCount = loadAs<std::uint32_t>(h + kEvlrCount);
        }
        return {};
    }

    // The point records' extent against a credible count and the file's size.
    Status checkAgainstFile(const LasInfo& info, Header& hd) const {
        hd.pointsEnd = info.pointOffset + info.count * std::uint64_t(info.recordLength);
        if (info.count > (std::uint64_t(1) << 48))
            return bad("a point count of " + std::to_string(info.count) + " is not credible");
        if (!hd.fileSize) return {};
        const std::uint64_t fileSize = *hd.fileSize;
        if (info.pointOffset > fileSize)
            return bad("offset to point data " + std::to_string(info.pointOffset) +
                       " is past the end of the file (" + std::to_string(fileSize) + " bytes)");
        if (hd.pointsEnd > fileSize)
            return bad(std::to_string(info.count) + " point records of " +
                       std::to_string(info.recordLength) + " bytes need " +
                       std::to_string(hd.pointsEnd - info.pointOffset) +
                       " bytes after the offset to point data, the file holds " +
                       std::to_string(fileSize - info.pointOffset) +
                       " (truncated, or the header's count is wrong)");
        return {};
    }

    // The VLRs and any bytes up to the points, verbatim; each VLR's extent checked, coordinate
    // systems noted, LAZ refused.
    Status readVlrs(LasInfo& info, const Header& hd) {
        const std::uint64_t vlrBytes = info.pointOffset - hd.size;
        if (!hd.fileSize && vlrBytes > kMaxBatchExtraBytes)
            return bad("more than 64 MiB of VLRs before the points (from a pipe)");
        info.vlrs.resize(vlrBytes);
        if (auto r = in_.read(info.vlrs.data(), vlrBytes); !r || *r < vlrBytes)
            return r ? bad("the file ends before the point data (truncated)") : r.error();
        std::size_t at = 0;
        for (std::uint32_t i = 0; i < hd.vlrCount; ++i) {
            if (at + kVlrHeader > vlrBytes)
                return bad("VLR " + std::to_string(i) + " of " + std::to_string(hd.vlrCount) +
                           " runs past the offset to point data");
            const unsigned char* v = info.vlrs.data() + at;
            const std::string user = userId(v + 2);
            const auto id = loadAs<std::uint16_t>(v + 18);
            const std::size_t length = loadAs<std::uint16_t>(v + 20);
            if (at + kVlrHeader + length > vlrBytes)
                return bad("VLR " + std::to_string(i) + " (" + user + " " + std::to_string(id) +
                           ", " + std::to_string(length) +
                           " bytes) runs past the offset to point data");
            if (user == "laszip encoded") return lazError(in_.name());
            noteRecord(info, user, id);
            at += kVlrHeader + length;
        }
        return {};
    }

    // EVLRs (1.4) of a regular file: checked against it, coordinate systems noted. Their bytes
    // are copied later, as the trailer element.
    Status checkEvlrs(LasInfo& info, const Header& hd) const {
        if (hd.evlrCount == 0 || !hd.fileSize) return {};
        const std::uint64_t fileSize = *hd.fileSize;
        if (hd.evlrStart < hd.pointsEnd || hd.evlrStart > fileSize)
            return bad("the start of the first EVLR, " + std::to_string(hd.evlrStart) +
                       ", is not between the end of the points and the end of the file");
        const std::string past =
            " of " + std::to_string(hd.evlrCount) + " runs past the end of the file (truncated)";
        std::uint64_t e = hd.evlrStart;
        for (std::uint32_t i = 0; i < hd.evlrCount; ++i) {
            unsigned char eh[kEvlrHeader];
            if (e + kEvlrHeader > fileSize ||
                ::pread(fd_, eh, kEvlrHeader, static_cast<off_t>(e)) !=
                    static_cast<ssize_t>(kEvlrHeader))
                return bad("EVLR " + std::to_string(i) + past);
            const auto length = loadAs<std::uint64_t>(eh + 20);
            if (length > fileSize - e - kEvlrHeader) return bad("EVLR " + std::to_string(i) + past);
            noteRecord(info, userId(eh + 2), loadAs<std::uint16_t>(eh + 18));
            e += kEvlrHeader + length;
        }
        return {};
    }

    const LasInfo* info_ = nullptr;
    std::vector<unsigned char> buf_;
    std::uint64_t done_ = 0;
};

class LasWriter final : public PointWriter {
  public:
    LasWriter(int fd, std::string name, const PointLayout& layout)
        : out_(fd, std::move(name)), info_(*layout.las) {}

    Status begin() override {
        std::vector<unsigned char> h = info_.header;
        for (int k = 0; k < 3; ++k) storeAs<double>(h.data() + kOffset + 8 * k, info_.offset[k]);
        if (auto s = out_.put(h.data(), h.size()); !s) return s;
        return out_.put(info_.vlrs.data(), info_.vlrs.size());
    }

    Status write(const PointBatch& b, bool) override {
        const std::size_t rl = info_.recordLength, n = b.size();
        buf_.resize(n * rl);
        for (std::size_t i = 0; i < n; ++i) {
            unsigned char* p = buf_.data() + i * rl;
            for (int k = 0; k < 3; ++k) {
                const double v = b.xyz.empty() ? double(b.xyzFloat[3 * i + k]) : b.xyz[3 * i + k];
                // rint, not nearbyint: glibc's nearbyint saves and restores the FP environment per
                // call
                const double q = std::rint((v - info_.offset[k]) / info_.scale[k]);
                if (!(q >= -2147483648.0 && q <= 2147483647.0))
                    return makeError(
                        Errc::parse,
                        out_.name() + ": point " + std::to_string(points_ + i) + ": " + "xyz"[k] +
                            " = " + std::to_string(v) +
                            (std::isfinite(v)
                                 ? " does not fit LAS's int32 at scale " +
                                       std::to_string(info_.scale[k]) + " and offset " +
                                       std::to_string(info_.offset[k]) +
                                       " (the input header's bounding box is "
                                       "smaller than its points?)"
                                 : " cannot be stored in LAS"));
                const auto c = static_cast<std::int32_t>(q);
                storeAs<std::int32_t>(p + 4 * k, c);
                lo_[k] = std::min(lo_[k], c);
                hi_[k] = std::max(hi_[k], c);
            }
            const std::size_t from = i == 0 ? 0 : b.extraEnd[i - 1];
            if (b.extraEnd[i] - from != rl - 12)
                return makeError(Errc::invalid_argument,
                                 out_.name() + ": a point record of another length");
            std::memcpy(p + 12, b.extra.data() + from, rl - 12);
        }
        points_ += n;
        return out_.put(buf_.data(), buf_.size());
    }

    Status writeRecords(std::size_t, const std::vector<unsigned char>& records,
                        std::size_t n) override {
        return out_.put(records.data(), n);
    }

    Status finish(std::uint64_t points) override {
        if (auto s = out_.flush(); !s) return s;
        if (points != info_.count)
            return makeError(Errc::invalid_argument, out_.name() + ": " + std::to_string(points) +
                                                         " points written where the header says " +
                                                         std::to_string(info_.count));
        // Bounds from the coordinates as stored; counts as written (each count field the input
        // set). The by-return counts, the waveform and EVLR starts are unchanged: every record
        // and every byte around the points keeps its size.
        if (points != 0) {
            unsigned char bounds[48];
            for (int k = 0; k < 3; ++k) {
                storeAs<double>(bounds + 16 * k, double(hi_[k]) * info_.scale[k] + info_.offset[k]);
                storeAs<double>(bounds + 16 * k + 8,
                                double(lo_[k]) * info_.scale[k] + info_.offset[k]);
            }
            if (auto s = patch(kBounds, bounds, sizeof bounds); !s) return s;
        }
        const unsigned char* h = info_.header.data();
        if (loadAs<std::uint32_t>(h + kLegacyCount) != 0) {
            const std::uint32_t legacy =
                points <= 0xFFFFFFFFu ? static_cast<std::uint32_t>(points) : 0u;
            if (auto s = patch(kLegacyCount, &legacy, 4); !s) return s;
        }
        if (info_.versionMinor >= 4 && loadAs<std::uint64_t>(h + kCount64) != 0)
            if (auto s = patch(kCount64, &points, 8); !s) return s;
        return {};
    }

  private:
    Status patch(std::size_t at, const void* p, std::size_t n) {
        return out_.patch(at, std::string_view(static_cast<const char*>(p), n));
    }
    ByteWriter out_;
    LasInfo info_;
    std::vector<unsigned char> buf_;
    std::uint64_t points_ = 0;
    std::int32_t lo_[3] = {std::numeric_limits<std::int32_t>::max(),
                           std::numeric_limits<std::int32_t>::max(),
                           std::numeric_limits<std::int32_t>::max()};
    std::int32_t hi_[3] = {std::numeric_limits<std::int32_t>::min(),
                           std::numeric_limits<std::int32_t>::min(),
                           std::numeric_limits<std::int32_t>::min()};
};

}  // namespace

std::uint32_t lasMinimumRecordLength(unsigned format) noexcept {
    static constexpr std::uint32_t lengths[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
    return format <= 10 ? lengths[format] : 0;
}

Status fitLasOffset(PointLayout& out, const std::array<double, 3>& lo,
                    const std::array<double, 3>& hi) {
    LasInfo& info = *out.las;
    constexpr double kLimit = 2147483647.0 - 1.0;  // a unit of margin for the rounding
    for (int k = 0; k < 3; ++k) {
        const double s = info.scale[k];
        auto fits = [&](double off) {
            return std::abs((lo[k] - off) / s) <= kLimit && std::abs((hi[k] - off) / s) <= kLimit;
        };
        if (!std::isfinite(lo[k]) || !std::isfinite(hi[k]))
            return makeError(Errc::unsupported,
                             "the transformed bounding box is not finite: LAS cannot hold it");
        if (fits(info.offset[k])) continue;
        if ((hi[k] - lo[k]) / std::abs(s) > 2 * kLimit)
            return makeError(Errc::unsupported,
                             std::string("the transformed points span ") +
                                 std::to_string(hi[k] - lo[k]) + " in " + "xyz"[k] +
                                 ", more than LAS's int32 holds at scale " + std::to_string(s));
        const double centre = 0.5 * (lo[k] + hi[k]);
        double chosen = centre;
        for (double step = 1e6 * std::abs(s); step >= std::abs(s); step /= 10) {
            const double c = std::round(centre / step) * step;
            if (fits(c)) {
                chosen = c;
                break;
            }
        }
        info.offset[k] = chosen;
        info.offsetChanged = true;
    }
    return {};
}

namespace detail {

Result<std::unique_ptr<PointReader>> openLasReader(int fd, std::string name) {
    return openedReader(std::make_unique<LasReader>(fd, std::move(name)));
}

std::unique_ptr<PointWriter> makeLasWriter(int fd, std::string name, const PointLayout& layout) {
    return std::make_unique<LasWriter>(fd, std::move(name), layout);
}

Result<PointLayout> lasOutputLayout(const PointLayout& in) {
    if (in.format != FileFormat::las)
        return makeError(Errc::unsupported,
                         std::string("LAS is written from LAS only (the input is ") +
                             formatName(in.format, in.encoding) +
                             "; its points would need a scale, offset and record format)");
    PointLayout l = in;
    l.las = std::make_shared<LasInfo>(*in.las);
    return l;
}

}  // namespace detail

}  // namespace vqm::io
