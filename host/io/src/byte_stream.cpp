#include "byte_stream.hpp"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace vqm::io::detail {

Error ioError(const std::string& name, const char* what, int err) {
    return makeError(Errc::io, name + ": " + what + " failed: " + std::strerror(err));
}

Status ByteReader::fill() {
    if (begin_ != 0) {
        std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
        end_ -= begin_;
        begin_ = 0;
    }
    while (!eof_ && end_ < buf_.size()) {
        const ssize_t n = ::read(fd_, buf_.data() + end_, buf_.size() - end_);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) return ioError(name_, "read", errno);
        if (n == 0) eof_ = true;
        end_ += static_cast<std::size_t>(n);
        break;  // one read: a pipe gives what it has
    }
    return {};
}

Result<std::size_t> ByteReader::want(std::size_t n) {
    while (avail() < n && !eof_)
        if (auto s = fill(); !s) return s.error();
    return avail();
}

Result<std::size_t> ByteReader::read(void* dst, std::size_t n) {
    auto* d = static_cast<unsigned char*>(dst);
    std::size_t got = 0;
    while (got < n) {
        if (avail() == 0) {
            if (eof_) break;
            if (n - got >= buf_.size()) {  // large reads go straight to the destination
                const ssize_t r = ::read(fd_, d + got, n - got);
                if (r < 0 && errno == EINTR) continue;
                if (r < 0) return ioError(name_, "read", errno);
                if (r == 0) eof_ = true;
                got += static_cast<std::size_t>(r);
                continue;
            }
            if (auto s = fill(); !s) return s.error();
            continue;
        }
        const std::size_t k = std::min(avail(), n - got);
        std::memcpy(d + got, data(), k);
        consume(k);
        got += k;
    }
    return got;
}

Result<bool> ByteReader::line(std::string_view& out) {
    std::size_t scanned = 0;
    while (true) {
        const auto* p = static_cast<const unsigned char*>(
            std::memchr(data() + scanned, '\n', avail() - scanned));
        if (p != nullptr || (eof_ && avail() != 0)) {
            const std::size_t len = p != nullptr ? std::size_t(p - data()) : avail();
            std::size_t l = len;
            if (l > 0 && data()[l - 1] == '\r') --l;
            out = std::string_view(reinterpret_cast<const char*>(data()), l);
            consume(p != nullptr ? len + 1 : len);
            return true;
        }
        if (eof_) return false;
        scanned = avail();
        if (avail() >= buf_.size())
            return makeError(Errc::parse, name_ + ": a line longer than 1 MiB");
        if (auto s = fill(); !s) return s.error();
    }
}

static bool isSpace(unsigned char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

Result<std::string_view> ByteReader::token() {
    while (true) {
        while (avail() != 0 && isSpace(*data())) consume(1);
        if (avail() != 0) break;
        if (eof_) return std::string_view();
        if (auto s = fill(); !s) return s.error();
    }
    std::size_t i = 0;
    while (true) {
        while (i < avail() && !isSpace(data()[i])) ++i;
        if (i < avail() || eof_) break;
        if (i > 4096) return makeError(Errc::parse, name_ + ": a value longer than 4096 bytes");
        if (auto s = fill(); !s) return s.error();
    }
    std::string_view t(reinterpret_cast<const char*>(data()), i);
    consume(i);  // the bytes stay in the buffer until the next fill
    return t;
}

Result<bool> ByteReader::atEnd(bool skipSpace) {
    while (true) {
        if (skipSpace)
            while (avail() != 0 && isSpace(*data())) consume(1);
        if (avail() != 0) return false;
        if (eof_) return true;
        if (auto s = fill(); !s) return s.error();
    }
}

Status ByteWriter::writeAll(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    while (n != 0) {
        const ssize_t w = ::write(fd_, b, n);
        if (w < 0 && errno == EINTR) continue;
        if (w < 0) return ioError(name_, "write", errno);
        if (w == 0) return ioError(name_, "write", EIO);
        b += w;
        n -= static_cast<std::size_t>(w);
        written_ += static_cast<std::uint64_t>(w);
    }
    return {};
}

Status ByteWriter::flush() {
    if (buf_.empty()) return {};
    auto s = writeAll(buf_.data(), buf_.size());
    buf_.clear();
    return s;
}

Status ByteWriter::patch(std::uint64_t offset, std::string_view bytes) {
    if (auto s = flush(); !s) return s;
    const ssize_t w = ::pwrite(fd_, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (w != static_cast<ssize_t>(bytes.size()))
        return ioError(name_, "write", w < 0 ? errno : EIO);
    return {};
}

namespace {
std::string_view stripPlus(std::string_view t) {
    if (t.size() > 1 && t[0] == '+' && t[1] != '-' && t[1] != '+') t.remove_prefix(1);
    return t;
}
template <typename T>
bool parseFloating(std::string_view text, T& out) {
    text = stripPlus(text);
    if (text.empty()) return false;
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
    if (p != text.data() + text.size()) return false;
    if (ec == std::errc::result_out_of_range) {
        // from_chars reports underflow and overflow alike; underflow rounds to zero.
        double d = std::strtod(std::string(text).c_str(), nullptr);
        if (std::isinf(d) || std::abs(d) > double(std::numeric_limits<T>::max())) return false;
        out = static_cast<T>(d);
        return true;
    }
    return ec == std::errc();
}
template <typename I>
bool parseInt(std::string_view text, unsigned char* dst) {
    text = stripPlus(text);
    I v{};
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || p != text.data() + text.size() || text.empty()) return false;
    std::memcpy(dst, &v, sizeof v);
    return true;
}
template <typename T>
T load(const unsigned char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
template <typename T>
void appendChars(T v, std::string& out) {
    char buf[64];
    const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, ec == std::errc() ? p : buf);
}
}  // namespace

bool parseDouble(std::string_view text, double& out) {
    return parseFloating(text, out);
}
bool parseFloat(std::string_view text, float& out) {
    return parseFloating(text, out);
}

bool parseScalar(std::string_view text, ScalarType t, unsigned char* dst) {
    switch (t) {
        case ScalarType::int8:
            return parseInt<std::int8_t>(text, dst);
        case ScalarType::uint8:
            return parseInt<std::uint8_t>(text, dst);
        case ScalarType::int16:
            return parseInt<std::int16_t>(text, dst);
        case ScalarType::uint16:
            return parseInt<std::uint16_t>(text, dst);
        case ScalarType::int32:
            return parseInt<std::int32_t>(text, dst);
        case ScalarType::uint32:
            return parseInt<std::uint32_t>(text, dst);
        case ScalarType::float32: {
            float f;
            if (!parseFloat(text, f)) return false;
            std::memcpy(dst, &f, 4);
            return true;
        }
        case ScalarType::float64: {
            double d;
            if (!parseDouble(text, d)) return false;
            std::memcpy(dst, &d, 8);
            return true;
        }
    }
    return false;
}

double loadScalar(const unsigned char* p, ScalarType t) {
    switch (t) {
        case ScalarType::int8:
            return load<std::int8_t>(p);
        case ScalarType::uint8:
            return load<std::uint8_t>(p);
        case ScalarType::int16:
            return load<std::int16_t>(p);
        case ScalarType::uint16:
            return load<std::uint16_t>(p);
        case ScalarType::int32:
            return load<std::int32_t>(p);
        case ScalarType::uint32:
            return load<std::uint32_t>(p);
        case ScalarType::float32:
            return load<float>(p);
        case ScalarType::float64:
            return load<double>(p);
    }
    return 0.0;
}

void storeScalar(double v, ScalarType t, unsigned char* dst) {
    auto put = [&](auto x) { std::memcpy(dst, &x, sizeof x); };
    switch (t) {
        case ScalarType::int8:
            put(static_cast<std::int8_t>(v));
            break;
        case ScalarType::uint8:
            put(static_cast<std::uint8_t>(v));
            break;
        case ScalarType::int16:
            put(static_cast<std::int16_t>(v));
            break;
        case ScalarType::uint16:
            put(static_cast<std::uint16_t>(v));
            break;
        case ScalarType::int32:
            put(static_cast<std::int32_t>(v));
            break;
        case ScalarType::uint32:
            put(static_cast<std::uint32_t>(v));
            break;
        case ScalarType::float32:
            put(static_cast<float>(v));
            break;
        case ScalarType::float64:
            put(v);
            break;
    }
}

void formatDouble(double v, std::string& out) {
    appendChars(v, out);
}
void formatFloat(float v, std::string& out) {
    appendChars(v, out);
}

void formatScalar(const unsigned char* p, ScalarType t, std::string& out) {
    switch (t) {
        case ScalarType::int8:
            appendChars(int(load<std::int8_t>(p)), out);
            break;
        case ScalarType::uint8:
            appendChars(unsigned(load<std::uint8_t>(p)), out);
            break;
        case ScalarType::int16:
            appendChars(load<std::int16_t>(p), out);
            break;
        case ScalarType::uint16:
            appendChars(load<std::uint16_t>(p), out);
            break;
        case ScalarType::int32:
            appendChars(load<std::int32_t>(p), out);
            break;
        case ScalarType::uint32:
            appendChars(load<std::uint32_t>(p), out);
            break;
        case ScalarType::float32:
            appendChars(load<float>(p), out);
            break;
        case ScalarType::float64:
            appendChars(load<double>(p), out);
            break;
    }
}

}  // namespace vqm::io::detail
