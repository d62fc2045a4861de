#include "vqm/result.hpp"

namespace vqm {

namespace {

struct ErrcName {
    Errc code;
    const char* name;
};

constexpr ErrcName kErrcNames[] = {
    {Errc::invalid_argument, "invalid argument"},
    {Errc::zero_quaternion, "zero quaternion"},
    {Errc::non_finite, "non-finite value"},
    {Errc::singular_matrix, "singular matrix"},
    {Errc::projective_matrix, "projective matrix"},
    {Errc::hierarchy_cycle, "hierarchy cycle"},
    {Errc::index_out_of_range, "index out of range"},
    {Errc::size_mismatch, "size mismatch"},
    {Errc::io, "I/O error"},
    {Errc::parse, "parse error"},
    {Errc::device, "device error"},
    {Errc::unsupported, "unsupported"},
    {Errc::no_vulkan, "no Vulkan"},
    {Errc::no_suitable_device, "no suitable device"},
    {Errc::out_of_device_memory, "out of device memory"},
    {Errc::device_lost, "device lost"},
};

}  // namespace

const char* errcName(Errc code) noexcept {
    for (const ErrcName& e : kErrcNames)
        if (e.code == code) return e.name;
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
