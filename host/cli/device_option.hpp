// The --device option that every vqm command shares, parsed without main() beside the transform
// options (transform_options.hpp), and the choice of device it leads to.
//
//   --device auto    (the default) a real Vulkan GPU (discrete, integrated or virtual) when there
//                    is one; otherwise the native CPU path (see chooseDevice for why)
//   --device cpu     the native CPU path (vqm::native, every core, vectorised)
//   --device gpu     the Vulkan path on the best usable Vulkan device, a software one (lavapipe)
//                    included
//   --device INDEX   the Vulkan device with that index (as `vqm devices` lists them)
//   --device NAME    the Vulkan device whose name contains NAME, ignoring case
//
// Exit codes: a value that is not one of these (an empty one) is bad usage (2), and so is an
// INDEX or NAME that names no device of this machine, or a NAME that matches several (both are a
// bad option value, like a typo). A device that exists but cannot run vqm, a machine without any
// Vulkan device (or loader, or driver), or a build without Vulkan is a failure (1).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "option_table.hpp"
#include "transform_options.hpp"
#include "vqm/result.hpp"

namespace vqm::cli {

struct DeviceChoice {
    enum class By { automatic, cpu, gpu, index, name };
    By by = By::automatic;
    std::uint32_t index = 0;  // By::index
    std::string name;         // By::name

    // "auto", "cpu", "gpu", the index, or the name as given.
    std::string text() const;
};

// Parses one --device value. Every error is a usage error.
Result<DeviceChoice> parseDeviceChoice(std::string_view value);

// The --device row of a command's option table (option_table.hpp), with the command's own help
// text; `hidden` when the command lists it in the shared paragraph (deviceOptionHelp) instead.
// A second --device, a missing value or one that looks like an option are usage errors.
constexpr OptionSpec deviceOptionSpec(std::string_view help = {}, bool hidden = false) {
    return option("--device", "D", "auto", help)
        .refusingOptionValues()
        .withMissingValue("--device needs a value: auto, cpu, gpu, a device index or a name")
        .asHidden(hidden);
}

// The setter of that row: parses VALUE into `out`.
inline Status setDeviceChoice(DeviceChoice& out, std::string_view value) {
    auto c = parseDeviceChoice(value);
    if (!c) return c.error();
    out = std::move(*c);
    return {};
}

// The paragraph of --help that describes --device, shared by every command.
std::string_view deviceOptionHelp();

// ---------------------------------------------------------------------------------------------
// The choice: what a DeviceChoice means on this machine. Pure (no Vulkan call), so that tests
// can try any machine.

// One Vulkan device as the choice sees it.
struct DeviceCandidate {
    enum class Type { other, integrated, discrete, virtual_gpu, cpu };
    std::uint32_t index = 0;
    std::string name;
    Type type = Type::other;
    std::string refusal;  // why it cannot run vqm; empty when it can
};

// What this machine offers: Vulkan devices, or why there are none.
struct DeviceInventory {
    bool vulkanBuilt = true;  // false: this vqm was built with VQM_BUILD_GPU=OFF
    // Set when the Vulkan loader, driver or instance failed ("no Vulkan device found: ...").
    std::optional<std::string> vulkanError;
    std::vector<DeviceCandidate> devices;
};

struct DevicePlan {
    enum class Target { cpu, vulkan };
    Target target = Target::cpu;
    std::uint32_t index = 0;  // Target::vulkan: the device to open
    // One line: why this target, e.g. "auto: the only Vulkan device, [0] llvmpipe (...), is a
    // software one (type cpu); the native CPU path is faster there".
    std::string why;
};

// Decides. Errors: Errc::invalid_argument (usage: no such index or name, an ambiguous name; the
// message lists the devices on one line), Errc::device (no usable Vulkan device for gpu, INDEX
// or NAME; a refused device) and Errc::unsupported (a Vulkan choice in a build without Vulkan).
//
// Why auto takes the CPU path when the only Vulkan devices are software ones: a software
// device (lavapipe) runs the same arithmetic on the same cores, through a JIT-compiled shader,
// buffer copies and submission overhead; on this machine `vqm apply` measured the native path
// far faster (bench/NOTES.md; README "The command line"). A real GPU always wins auto.
Result<DevicePlan> chooseDevice(const DeviceChoice& choice, const DeviceInventory& inventory);

const char* candidateTypeName(DeviceCandidate::Type type) noexcept;
// "[0] llvmpipe (LLVM 15.0.6, 256 bits) (cpu)", with ": refused, <why>" when refused.
std::string describeCandidate(const DeviceCandidate& d);

}  // namespace vqm::cli
