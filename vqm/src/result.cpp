#include "vqm/result.hpp"

namespace vqm {

const char* errcName(Errc code) noexcept {
    switch (code) {
        case Errc::invalid_argument:
            return "invalid argument";
        case Errc::zero_quaternion:
            return "zero quaternion";
        case Errc::non_finite:
            return "non-finite value";
        case Errc::singular_matrix:
            return "singular matrix";
        case Errc::projective_matrix:
            return "projective matrix";
        case Errc::hierarchy_cycle:
            return "hierarchy cycle";
        case Errc::index_out_of_range:
            return "index out of range";
        case Errc::size_mismatch:
            return "size mismatch";
        case Errc::io:
            return "I/O error";
        case Errc::parse:
            return "parse error";
        case Errc::device:
            return "device error";
        case Errc::unsupported:
            return "unsupported";
        case Errc::no_vulkan:
            return "no Vulkan";
        case Errc::no_suitable_device:
            return "no suitable device";
        case Errc::out_of_device_memory:
            return "out of device memory";
        case Errc::device_lost:
            return "device lost";
    }
    return "unknown error";
}

bool isDeviceError(Errc code) noexcept {
    switch (code) {
        case Errc::device:
        case Errc::no_vulkan:
        case Errc::no_suitable_device:
        case Errc::out_of_device_memory:
        case Errc::device_lost:
            return true;
        default:
            return false;
    }
}

}  // namespace vqm
