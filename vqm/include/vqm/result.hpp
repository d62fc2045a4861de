// Error reporting for the vqm library: every fallible call returns a Result that says why it
// failed. Nothing in vqm aborts the process or exits; throwing accessors exist for callers that
// prefer exceptions (value() on a failed Result throws vqm::Exception).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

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
    device,              // a Vulkan or device failure not named below
    unsupported,         // valid input this build or device cannot handle
    // Device failures a caller may want to tell apart (isDeviceError() is true for each):
    no_vulkan,             // no Vulkan loader, or a loader with no driver (no device at all)
    no_suitable_device,    // devices exist, but none the selection accepts (Error::refusals)
    out_of_device_memory,  // VK_ERROR_OUT_OF_DEVICE_MEMORY
    device_lost,           // VK_ERROR_DEVICE_LOST
};

// "invalid argument", "device error", "no Vulkan", ...: a short name for messages and logs.
const char* errcName(Errc code) noexcept;
// True for Errc::device and the device failures listed after it.
bool isDeviceError(Errc code) noexcept;

// Why a call failed. `message` is the one line a user reads; the other fields keep the cause
// for a caller that acts on it (in the manner of vk-bootstrap's Error{type, vk_result,
// detailed_failure_reasons}). vqm does not include Vulkan: vkResult is the VkResult as an int32.
struct Error {
    Errc code = Errc::invalid_argument;
    std::string message;
    // The VkResult of the Vulkan call that failed (negative), or 0 (VK_SUCCESS) when the failure
    // is not a Vulkan call's.
    std::int32_t vkResult = 0;
    // Device selection (Errc::no_suitable_device): one line per refused device, "[index] name:
    // reason", in device order; empty otherwise.
    std::vector<std::string> refusals;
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
    Error e;
    e.code = code;
    e.message = std::move(message);
    return e;
}

}  // namespace vqm
