#include "point_text.hpp"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>

#include "number_text.hpp"
#include "transform_options.hpp"

namespace vqm::cli {
namespace {

// '\n' ends a line and never reaches the line parser.
inline bool isBlank(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// The shortest form that reads back as the same T, in fixed or scientific notation, whichever
// is shorter. Above 10^max_digits10 the fixed form would spell out more digits than T holds
// (1797693134862315683840 for 1.7976931348623157e21), so scientific is used there.
template <typename T>
char* formatNumber(char* first, char* last, T value) {
    constexpr T kFixedLimit = sizeof(T) == sizeof(float) ? T(1e9) : T(1e17);
    if (std::abs(value) >= kFixedLimit)
        return std::to_chars(first, last, value, std::chars_format::scientific).ptr;
    return std::to_chars(first, last, value).ptr;
}

std::string lineError(std::uint64_t line, const std::string& what) {
    return "line " + std::to_string(line) + ": " + what;
}

}  // namespace

template <typename T>
PointTextReader<T>::PointTextReader(int fd, std::size_t blockBytes)
    : fd_(fd), buf_(blockBytes < 64 ? 64 : blockBytes) {}

template <typename T>
bool PointTextReader<T>::refill() {
    // Keep the unfinished line, move it to the front and read after it.
    if (begin_ != 0) {
        std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
        end_ -= begin_;
        begin_ = 0;
    }
    if (end_ == buf_.size()) {
        error_ = makeError(Errc::parse,
                           lineError(line_ + 1, "longer than " + std::to_string(buf_.size()) +
                                                    " bytes; expected x y z"));
        return false;
    }
    while (true) {
        const ssize_t n = ::read(fd_, buf_.data() + end_, buf_.size() - end_);
        if (n > 0) {
            end_ += static_cast<std::size_t>(n);
            return true;
        }
        if (n == 0) {
            eof_ = true;
            return true;
        }
        if (errno == EINTR) continue;
        error_ = makeError(Errc::io, std::string("read failed: ") + std::strerror(errno));
        return false;
    }
}

template <typename T>
bool PointTextReader<T>::parseLine(const char* first, const char* last, T* out, bool& isPoint) {
    const char* p = first;
    while (p != last && isBlank(*p)) ++p;
    isPoint = p != last && *p != '#';
    if (!isPoint) return true;
    std::size_t fields = 0;
    while (p != last) {
        const char* const token = p;
        while (p != last && !isBlank(*p)) ++p;
        if (fields < 3) {
            const NumberParse r = parseNumber(token, p, out[fields]);
            if (r != NumberParse::ok) {
                const std::string_view text(token, static_cast<std::size_t>(p - token));
                std::string what = "'" + printable(text) + "' ";
                if (r == NumberParse::out_of_range)
                    what += sizeof(T) == sizeof(float)
                                ? "is out of range for float precision (try --precision double)"
                                : "is out of range for double precision";
                else if (text.find(',') != std::string_view::npos)
                    what += "is not a number (separate x y z by spaces, not commas)";
                else
                    what += "is not a number";
                error_ = makeError(Errc::parse, lineError(line_, what));
                return false;
            }
        }
        ++fields;
        while (p != last && isBlank(*p)) ++p;
    }
    if (fields != 3) {
        error_ = makeError(Errc::parse, lineError(line_, "expected 3 numbers (x y z), found " +
                                                             std::to_string(fields)));
        return false;
    }
    return true;
}

template <typename T>
std::size_t PointTextReader<T>::read(std::span<T> xyz) {
    const std::size_t want = xyz.size() / 3;
    std::size_t got = 0;
    while (got < want && !error_) {
        if (begin_ == end_ && eof_) break;
        const char* const b = buf_.data() + begin_;
        const char* const e = buf_.data() + end_;
        const auto* nl =
            static_cast<const char*>(std::memchr(b, '\n', static_cast<std::size_t>(e - b)));
        if (nl == nullptr && !eof_) {
            if (!refill()) break;
            continue;
        }
        // A last line without a newline ends at the end of the input.
        const char* const lineEnd = nl != nullptr ? nl : e;
        ++line_;
        bool isPoint = false;
        if (!parseLine(b, lineEnd, xyz.data() + 3 * got, isPoint)) break;
        if (isPoint) ++got;
        begin_ = nl != nullptr ? static_cast<std::size_t>(nl + 1 - buf_.data()) : end_;
    }
    return got;
}

PointTextWriter::PointTextWriter(int fd, std::size_t flushBytes)
    : fd_(fd), flushBytes_(flushBytes), buf_(flushBytes + 256) {}

template <typename T>
Status PointTextWriter::write(std::span<const T> xyz) {
    if (error_) return *error_;
    // The longest shortest-form double is 24 characters ("-2.2250738585072014e-308").
    constexpr std::size_t kNumberMax = 32;
    for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
        char* p = buf_.data() + used_;
        char* const end = p + 3 * (kNumberMax + 1);
        for (std::size_t k = 0; k < 3; ++k) {
            p = formatNumber(p, end, xyz[i + k]);
            *p++ = k < 2 ? ' ' : '\n';
        }
        used_ = static_cast<std::size_t>(p - buf_.data());
        if (used_ >= flushBytes_) {
            if (auto s = flush(); !s) return s;
        }
    }
    return {};
}

Status PointTextWriter::flush() {
    if (error_) return *error_;
    std::size_t done = 0;
    while (done < used_) {
        const ssize_t n = ::write(fd_, buf_.data() + done, used_ - done);
        if (n >= 0) {
            done += static_cast<std::size_t>(n);
            continue;
        }
        if (errno == EINTR) continue;
        error_ = makeError(Errc::io, std::string("write failed: ") + std::strerror(errno));
        return *error_;
    }
    used_ = 0;
    return {};
}

template class PointTextReader<float>;
template class PointTextReader<double>;
template Status PointTextWriter::write<float>(std::span<const float>);
template Status PointTextWriter::write<double>(std::span<const double>);

}  // namespace vqm::cli
