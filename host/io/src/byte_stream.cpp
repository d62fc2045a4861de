#include "byte_stream.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <type_traits>

namespace vqm::io::detail {

Error ioError(const std::string& name, const char* what, int err) {
    return makeError(Errc::io, name + ": " + what + " failed: " + std::strerror(err));
}

std::optional<std::uint64_t> regularFileSize(int fd) {
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) return static_cast<std::uint64_t>(st.st_size);
    return std::nullopt;
}

std::vector<std::string_view> words(std::string_view line, std::string_view separators) {
    std::vector<std::string_view> w;
    std::size_t i = 0;
    while (i < line.size()) {
        i = std::min(line.find_first_not_of(separators, i), line.size());
        const std::size_t j = std::min(line.find_first_of(separators, i), line.size());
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

Status ByteReader::expectEnd(bool skipSpace, std::string_view whatFollows) {
    while (true) {
        if (skipSpace)
            while (avail() != 0 && isSpace(*data())) consume(1);
        if (avail() != 0) return makeError(Errc::parse, name_ + ": " + std::string(whatFollows));
        if (eof_) return {};
        if (auto s = fill(); !s) return s;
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
    return withType(t, [&](auto tag) {
        using T = decltype(tag);
        if constexpr (std::is_floating_point_v<T>) {
            T v;
            if (!parseFloating(text, v)) return false;
            std::memcpy(dst, &v, sizeof v);
            return true;
        } else {
            return parseInt<T>(text, dst);
        }
    });
}

double loadScalar(const unsigned char* p, ScalarType t) {
    return withType(t, [&](auto tag) { return static_cast<double>(loadAs<decltype(tag)>(p)); });
}

void storeScalar(double v, ScalarType t, unsigned char* dst) {
    withType(t, [&](auto tag) { storeAs(dst, static_cast<decltype(tag)>(v)); });
}

void formatDouble(double v, std::string& out) {
    appendChars(v, out);
}
void formatFloat(float v, std::string& out) {
    appendChars(v, out);
}

void formatScalar(const unsigned char* p, ScalarType t, std::string& out) {
    // Unary + promotes the 8-bit types to int, which to_chars writes as a number.
    withType(t, [&](auto tag) { appendChars(+loadAs<decltype(tag)>(p), out); });
}

}  // namespace vqm::io::detail
