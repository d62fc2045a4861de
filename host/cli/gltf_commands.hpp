// `vqm pose`, `vqm skin` and `vqm render`: a glTF model (vqm/gltf) posed at an animation time and
// printed as JSON, or skinned and written as PLY/OBJ, or skinned for many instances on the device
// with a throughput report, or rendered into a PNG. The options pose and skin share are parsed by
// parseGltfOptions; render's table reuses their rows' setters (gltfRow, setGltf*).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "device_option.hpp"
#include "number_text.hpp"
#include "option_table.hpp"
#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/skinning.hpp"

#if VQM_CLI_GPU
#include "vqm/gpu/context.hpp"
#endif

namespace vqm::cli {

// One --layer ANIM:TIME:WEIGHT as given (the animation resolved by startGltfCommand).
struct LayerOption {
    std::string animation;
    double time = 0.0;
    double weight = 1.0;
};

struct GltfOptions {
    std::string model;
    std::string out;                       // vqm skin: OUT.ply or OUT.obj
    bool obj = false;                      // OUT ends in .obj (any case), not .ply
    std::optional<std::string> animation;  // --animation NAME|INDEX|rest; default: the first clip
    double time = 0.0;                     // --time SECONDS
    bool timeGiven = false;
    std::vector<LayerOption> layers;  // --layer ANIM:TIME:WEIGHT, up to 4 (pose, skin)
    bool loop = false;                // --loop
    std::int32_t skin = 0;            // --skin INDEX (vqm pose)
    std::size_t instances = 0;        // --instances K (vqm skin)
    double timeStep = 0.0;            // --time-step DT (vqm skin --instances)
    bool timeStepGiven = false;
    SkinningMethod method = SkinningMethod::linear;  // --method lbs|dqs (vqm skin)
    DeviceChoice device;
    bool help = false;
};

// A glTF command's row: a flag may be repeated, an option given twice is refused before its value.
constexpr OptionSpec gltfRow(std::string_view name, std::string_view value,
                             std::string_view defaultValue, std::string_view help) {
    return option(name, value, defaultValue, help)
        .withRepeat(value.empty() ? Repeat::allowed : Repeat::refusedBeforeValue);
}

// The setters of the rows the glTF commands share (--animation, --time, --instances,
// --time-step, --device); their messages name the option. Every error is a usage error.
Status setGltfAnimation(GltfOptions& o, std::string_view v);
Status setGltfTime(GltfOptions& o, std::string_view v);
Status setGltfInstances(GltfOptions& o, std::string_view v);
Status setGltfTimeStep(GltfOptions& o, std::string_view v);
Status setGltfDevice(GltfOptions& o, std::string_view v);
Status setGltfLayer(GltfOptions& o, std::string_view v);

// A count option (--skin, --instances, --frames): a whole number below 2^32 that `accept` takes,
// else `refusal`; "NAME: 'V' is not a count" when it is no whole number.
template <class T>
Status setCount(T& out, std::string_view name, std::string_view v, bool (*accept)(std::uint64_t),
                const char* refusal) {
    double d = 0;
    if (parseNumber(v.data(), v.data() + v.size(), d) != NumberParse::ok ||
        !(d >= 0 && d < 4294967296.0) || d != std::floor(d))
        return usage(std::string(name) + ": '" + printable(v) + "' is not a count");
    const auto k = static_cast<std::uint64_t>(d);
    if (!accept(k)) return usage(refusal);
    out = static_cast<T>(k);
    return {};
}

// `skin`: true for vqm skin (OUT, --instances and --time-step allowed), false for vqm pose
// (--skin allowed). Every error is a usage error.
Result<GltfOptions> parseGltfOptions(std::span<const std::string_view> args, bool skin);

// The animation --animation names in `model` (an index, or a clip's name; "rest" or a model
// without animations: -1, the rest pose). Errc::invalid_argument (usage) when none matches.
Result<std::int32_t> resolveAnimation(const gltf::Model& model,
                                      const std::optional<std::string>& animation,
                                      std::string_view option = "--animation");

// What both commands do first: parse, --help, load the model, resolve --animation and --device.
// Returns nothing, with `code` set, when the command is over (help printed, or one error line
// written: usage 2, an unreadable or invalid model 1).
struct GltfCommandStart {
    GltfOptions options;
    gltf::Model model;
    std::int32_t animation = -1;          // -1: the rest pose, or --layer's clips instead
    std::vector<gltf::PoseLayer> layers;  // --layer, resolved; empty: --animation at --time
    gltf::TimeMode mode = gltf::TimeMode::clamp;
    DevicePlan plan;
};
std::optional<GltfCommandStart> startGltfCommand(std::span<const std::string_view> args, bool skin,
                                                 const StreamFds& fds, ExitCode& code);
// The same after the parse and --help: load, --animation, --device (vqm render parses its own).
std::optional<GltfCommandStart> startGltfCommand(GltfOptions options, const StreamFds& fds,
                                                 ExitCode& code);

struct ValidationSink;
// The device a command opened: the CPU (no context) or a Vulkan context, validated when
// VQM_VALIDATION asks for it.
struct GltfDevice {
    std::string name = "cpu reference";
#if VQM_CLI_GPU
    std::optional<gpu::Context> context;
#endif
    std::shared_ptr<ValidationSink> sink;

    // Errc::device when the validation layer reported anything so far.
    Status validationStatus() const;
};
Result<GltfDevice> openGltfDevice(const DevicePlan& plan, const StreamFds& fds);

ExitCode poseCommand(std::span<const std::string_view> args, const StreamFds& fds);
ExitCode skinCommand(std::span<const std::string_view> args, const StreamFds& fds);
ExitCode renderCommand(std::span<const std::string_view> args, const StreamFds& fds);
std::string_view poseHelp();
std::string_view skinHelp();
std::string_view renderHelp();

}  // namespace vqm::cli
