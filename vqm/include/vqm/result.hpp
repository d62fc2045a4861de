// Error reporting for the vqm library: every fallible call returns a Result that says why it
// failed. Nothing in vqm aborts the process or exits; throwing accessors exist for callers that
// prefer exceptions (value() on a failed Result throws vqm::Exception).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace vqm {

enum class Errc {
    invalid_argument,    // a size, count, stride or option that does not fit
    zero_quaternion,     // |q| == 0 cannot be normalised into a rotation
    non_finite,          // NaN or infinity in an input
    singular_matrix,     // det M == 0 where an inverse is needed
    projective_matrix,   // a 4x4 whose bottom row is not (0,0,0,1)
    hierarchy_cycle,     // a parent array that is not a forest
    index_out_of_range,  // a parent or joint index outside its array
    size_mismatch,       // spans whose lengths disagree
    io,                  // reading or writing a file
    parse,               // malformed text or file contents
    device,              // a Vulkan or device failure
    unsupported,         // valid input this build or device cannot handle
};

const char* errcName(Errc code) noexcept;

struct Error {
    Errc code = Errc::invalid_argument;
    std::string message;
};

class Exception : public std::runtime_error {
  public:
    explicit Exception(Error error) : std::runtime_error(error.message), error_(std::move(error)) {}
    const Error& error() const noexcept { return error_; }

  private:
    Error error_;
};

// A value or the Error that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
  public:
    Result(T value) : state_(std::move(value)) {}      // NOLINT: implicit by design
    Result(Error error) : state_(std::move(error)) {}  // NOLINT: implicit by design

    bool ok() const noexcept { return state_.index() == 0; }
    explicit operator bool() const noexcept { return ok(); }

    const T& value() const& {
        if (!ok()) throw Exception(std::get<1>(state_));
        return std::get<0>(state_);
    }
    T& value() & {
        if (!ok()) throw Exception(std::get<1>(state_));
        return std::get<0>(state_);
    }
    T&& value() && {
        if (!ok()) throw Exception(std::get<1>(state_));
        return std::get<0>(std::move(state_));
    }
    const T& operator*() const& { return value(); }
    T& operator*() & { return value(); }
    const T* operator->() const { return &value(); }
    T* operator->() { return &value(); }

    // Precondition: !ok().
    const Error& error() const& { return std::get<1>(state_); }

  private:
    std::variant<T, Error> state_;
};

// Success, or the Error that explains the failure.
class [[nodiscard]] Status {
  public:
    Status() = default;
    Status(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT: implicit by design

    bool ok() const noexcept { return ok_; }
    explicit operator bool() const noexcept { return ok_; }
    // Precondition: !ok().
    const Error& error() const { return error_; }
    void throwIfError() const {
        if (!ok_) throw Exception(error_);
    }

  private:
    Error error_{};
    bool ok_ = true;
};

inline Error makeError(Errc code, std::string message) {
    return Error{code, std::move(message)};
}

}  // namespace vqm
