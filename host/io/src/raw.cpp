// Raw packed float32 / float64 x,y,z (.f32, .f64) reader and writer (point_file.hpp).
#include <unistd.h>

#include <algorithm>
#include <cerrno>

#include "byte_stream.hpp"
#include "formats.hpp"

namespace vqm::io {

using namespace detail;

namespace {

template <typename T>
class RawReader final : public FileReader {
  public:
    RawReader(int fd, std::string name) : FileReader(fd, std::move(name)) {
        layout_.format = sizeof(T) == 4 ? FileFormat::f32 : FileFormat::f64;
        layout_.coordType = sizeof(T) == 4 ? ScalarType::float32 : ScalarType::float64;
    }
    // The count from the size of a regular file; unknown for a pipe.
    Status open() {
        if (const auto size = regularFileSize(fd_)) {
            if (*size % (3 * sizeof(T)) != 0)
                return makeError(Errc::parse, in_.name() + ": its size, " + std::to_string(*size) +
                                                  " bytes, is not a multiple of " +
                                                  std::to_string(3 * sizeof(T)) +
                                                  " (packed x y z; truncated?)");
            layout_.count = *size / (3 * sizeof(T));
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
                auto got = readValues(b.xyzFloat.data(), maxPoints, b);
                if (!got) return got.error();
                b.xyzFloat.resize(*got);
                return {};
            }
        }
        buf_.resize(3 * maxPoints);
        auto got = readValues(buf_.data(), maxPoints, b);
        if (!got) return got.error();
        b.xyz.resize(*got);
        for (std::size_t i = 0; i < *got; ++i) b.xyz[i] = static_cast<double>(buf_[i]);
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
    // Up to maxPoints whole points into dst; how many values (3 a point) it holds. Sets b.end
    // when no points follow.
    Result<std::size_t> readValues(T* dst, std::size_t maxPoints, PointBatch& b) {
        auto got = in_.read(dst, 3 * maxPoints * sizeof(T));
        if (!got) return got.error();
        if (*got % (3 * sizeof(T)) != 0)
            return makeError(Errc::parse, in_.name() + ": the file ends inside point " +
                                              std::to_string(done_ + *got / (3 * sizeof(T))) +
                                              " (truncated)");
        done_ += *got / (3 * sizeof(T));
        b.end = *got < 3 * maxPoints * sizeof(T) || (layout_.count && done_ == *layout_.count);
        return *got / sizeof(T);
    }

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

namespace detail {

Result<std::unique_ptr<PointReader>> openRawReader(int fd, std::string name, FileFormat format) {
    if (format == FileFormat::f32)
        return openedReader(std::make_unique<RawReader<float>>(fd, std::move(name)));
    return openedReader(std::make_unique<RawReader<double>>(fd, std::move(name)));
}

std::unique_ptr<PointWriter> makeRawWriter(int fd, std::string name, FileFormat format) {
    if (format == FileFormat::f32) return std::make_unique<RawWriter<float>>(fd, std::move(name));
    return std::make_unique<RawWriter<double>>(fd, std::move(name));
}

}  // namespace detail

}  // namespace vqm::io
