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
    }
    return "unknown error";
}

}  // namespace vqm
