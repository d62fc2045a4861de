// EngineOptions: the device settings a command line gives (--form), carried through
// openEngine() (engines.hpp) down to the job that runs the points.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "option_table.hpp"
#include "vqm/result.hpp"

namespace vqm::cli {

// Device settings carried from the command line (--form) down to the job that runs the points.
// The CPU engines have one form of the arithmetic and no chunks: they ignore these.
struct EngineOptions {
    // The GPU point shader's form (vqm::gpu::TransformForm): affine, [R M | v] r with the 3x4
    // matrix made once on the host (the default); quaternion, q (M r) q^-1 + v as formula (1)
    // reads. Both give formula (1) and differ by float rounding.
    enum class Form { affine, quaternion };
    Form form = Form::affine;
    std::uint32_t pointsPerInvocation = 0;  // 1, 4, 8 or 16; 0: the device's default
    std::size_t chunkBytes = 0;             // a device chunk buffer's size; 0: the default
};

// The --form row of vqm apply and vqm transform, and its setter.
constexpr OptionSpec formOptionSpec() {
    return option("--form", "affine|quaternion", "affine",
                  "the point shader's form on a Vulkan device: affine (default), the\n"
                  "3x4 matrix [R M | v] made once on the host, or quaternion,\n"
                  "q (M r) q^-1 + v as formula (1); they differ by float rounding.\n"
                  "The CPU paths have one form and ignore it");
}
Status setEngineForm(EngineOptions& options, std::string_view value);

}  // namespace vqm::cli
