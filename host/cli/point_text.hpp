// Points as text: the "x y z" lines that vqm apply reads and writes.
//
// Input rules: numbers are separated by spaces or tabs (a '\r' before the newline is ignored, so
// CRLF files read); a line that is empty, white space only, or whose first non-blank character
// is '#' is skipped and produces no output; every other line must hold exactly three numbers.
// Lines are numbered from 1, skipped ones included, so an error names the line an editor shows.
// "inf" and "nan" are numbers and pass through the transform as IEEE arithmetic makes them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include "vqm/result.hpp"

namespace vqm::cli {

// A heap array left uninitialised (std::vector would zero it): the pages of a large block or
// batch are touched only as data fills them, so a short input starts in microseconds.
template <typename T>
class RawBuffer {
  public:
    explicit RawBuffer(std::size_t n) : data_(new T[n]), size_(n) {}
    T* data() const { return data_.get(); }
    std::size_t size() const { return size_; }

  private:
    std::unique_ptr<T[]> data_;
    std::size_t size_;
};

// Reads packed x,y,z triples from a file descriptor in blocks of `blockBytes`, which is also
// the longest line it accepts. Holds one block, never the whole input.
template <typename T>
class PointTextReader {
  public:
    explicit PointTextReader(int fd, std::size_t blockBytes = std::size_t(1) << 20);

    // Parses up to xyz.size() / 3 points into xyz and returns how many it parsed. Fewer than
    // asked means the end of the input or an error (see error()); the points before a bad line
    // are returned and are valid. After an error every call returns 0.
    std::size_t read(std::span<T> xyz);

    // The error that stopped reading: Errc::parse for a bad line (the message starts with
    // "line N: "), Errc::io for a failed read.
    const std::optional<Error>& error() const { return error_; }
    bool done() const { return error_.has_value() || (eof_ && begin_ == end_); }
    // Lines consumed so far, skipped lines included.
    std::uint64_t lines() const { return line_; }

  private:
    bool refill();
    bool parseLine(const char* first, const char* last, T* out, bool& isPoint);

    int fd_;
    RawBuffer<char> buf_;
    std::size_t begin_ = 0, end_ = 0;
    bool eof_ = false;
    std::uint64_t line_ = 0;
    std::optional<Error> error_;
};

// Buffered writer to a file descriptor. Each point is written as "x y z\n" with the shortest
// decimal form that reads back as the same T (std::to_chars without a precision; scientific
// from 1e9 in float, 1e17 in double): at most 9 significant digits for float and 17 for
// double, fewer where fewer are exact (1, 0.5, 1e-07).
class PointTextWriter {
  public:
    explicit PointTextWriter(int fd, std::size_t flushBytes = std::size_t(1) << 20);

    // Appends the points of packed xyz (size a multiple of 3), flushing whenever the buffer
    // passes flushBytes. Fails with Errc::io when a write fails; nothing is retried after that.
    template <typename T>
    Status write(std::span<const T> xyz);
    // Writes what is buffered.
    Status flush();

  private:
    int fd_;
    std::size_t flushBytes_;
    RawBuffer<char> buf_;
    std::size_t used_ = 0;
    std::optional<Error> error_;
};

extern template class PointTextReader<float>;
extern template class PointTextReader<double>;
extern template Status PointTextWriter::write<float>(std::span<const float>);
extern template Status PointTextWriter::write<double>(std::span<const double>);

}  // namespace vqm::cli
