// Buffered reading and writing of a file descriptor, and the number text shared by the formats.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "vqm/io/point_file.hpp"

namespace vqm::io::detail {

static_assert(std::endian::native == std::endian::little,
              "the canonical encoding of extras is the host's: little endian only");

constexpr std::size_t kBlock = std::size_t(1) << 20;

Error ioError(const std::string& name, const char* what, int err);

// The size of the regular file open on fd; nullopt for a pipe, a terminal or a failed fstat.
std::optional<std::uint64_t> regularFileSize(int fd);

// The words of a line, split at any of `separators`.
std::vector<std::string_view> words(std::string_view line, std::string_view separators);
// At most 40 characters of s for a message, control characters as '?', "..." when cut.
std::string clip(std::string_view s);

// f(T{}) for the C++ type T of scalar type t: one dispatch for every conversion of scalars.
using ScalarTypes = std::tuple<std::int8_t, std::uint8_t, std::int16_t, std::uint16_t, std::int32_t,
                               std::uint32_t, float, double>;  // in ScalarType's order
template <std::size_t I = 0, typename F>
auto withType(ScalarType t, F&& f) {
    using T = std::tuple_element_t<I, ScalarTypes>;
    if constexpr (I + 1 == std::tuple_size_v<ScalarTypes>)
        return f(T{});
    else
        return static_cast<std::size_t>(t) == I ? f(T{}) : withType<I + 1>(t, f);
}

// A T from the (little-endian, unaligned) bytes at p, and back.
template <typename T>
T loadAs(const unsigned char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
template <typename T>
void storeAs(unsigned char* p, T v) {
    std::memcpy(p, &v, sizeof v);
}

class ByteReader {
  public:
    ByteReader(int fd, std::string name) : fd_(fd), name_(std::move(name)), buf_(kBlock) {}
    // Makes at least n bytes (n <= kBlock) available unless the file ends first; returns how
    // many are available.
    Result<std::size_t> want(std::size_t n);
    const unsigned char* data() const { return buf_.data() + begin_; }
    std::size_t avail() const { return end_ - begin_; }
    void consume(std::size_t n) { begin_ += n; }
    // Reads exactly n bytes into dst; got < n at the end of the file.
    Result<std::size_t> read(void* dst, std::size_t n);
    // The next line without its line end ('\n', and a '\r' before it). False at the end.
    // A line longer than one block is an error.
    Result<bool> line(std::string_view& out);
    // The next white-space separated token; empty at the end. Longer than 4096: an error.
    Result<std::string_view> token();
    // Errc::parse, "NAME: " + whatFollows, when anything but white space (skipSpace) or
    // anything at all follows.
    Status expectEnd(bool skipSpace, std::string_view whatFollows);
    const std::string& name() const { return name_; }

  private:
    Status fill();
    int fd_;
    std::string name_;
    std::vector<unsigned char> buf_;
    std::size_t begin_ = 0, end_ = 0;
    bool eof_ = false;
};

// The base of a reader of a file through a ByteReader: the descriptor (for fstat, seeks and
// preads) and the buffered stream.
class FileReader : public PointReader {
  public:
    FileReader(int fd, std::string name) : fd_(fd), in_(fd, std::move(name)) {}

  protected:
    int fd_;
    ByteReader in_;
};

class ByteWriter {
  public:
    ByteWriter(int fd, std::string name) : fd_(fd), name_(std::move(name)) { buf_.reserve(kBlock); }
    Status put(const void* p, std::size_t n) {
        if (buf_.size() + n > kBlock) {
            if (auto s = flush(); !s) return s;
            if (n > kBlock) return writeAll(p, n);
        }
        const auto* b = static_cast<const unsigned char*>(p);
        buf_.insert(buf_.end(), b, b + n);
        return {};
    }
    Status put(std::string_view s) { return put(s.data(), s.size()); }
    Status flush();
    std::uint64_t offset() const { return written_ + buf_.size(); }
    // Overwrites bytes already flushed, at `offset`.
    Status patch(std::uint64_t offset, std::string_view bytes);
    const std::string& name() const { return name_; }

  private:
    Status writeAll(const void* p, std::size_t n);
    int fd_;
    std::string name_;
    std::vector<unsigned char> buf_;
    std::uint64_t written_ = 0;
};

// Parses all of text as a number of type T (a leading '+' allowed, "nan"/"inf" for floats).
bool parseDouble(std::string_view text, double& out);
bool parseFloat(std::string_view text, float& out);
// Parses `text` as a value of type t into its little-endian bytes at dst (scalarSize(t)).
bool parseScalar(std::string_view text, ScalarType t, unsigned char* dst);
// The value of the little-endian scalar at p, as double.
double loadScalar(const unsigned char* p, ScalarType t);
// Appends the shortest text of the little-endian scalar at p.
void formatScalar(const unsigned char* p, ScalarType t, std::string& out);
void formatDouble(double v, std::string& out);
void formatFloat(float v, std::string& out);
// Stores v converted to t, little endian.
void storeScalar(double v, ScalarType t, unsigned char* dst);
inline void byteswap(unsigned char* p, std::size_t n) {
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(p[i], p[n - 1 - i]);
}

}  // namespace vqm::io::detail
