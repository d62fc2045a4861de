// `vqm pose` and `vqm skin`: a glTF model (vqm/gltf) posed at an animation time and printed as
// JSON, or skinned and written as PLY/OBJ, or skinned for many instances on the device with a
// throughput report. The options both share are parsed by parseGltfOptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "commands.hpp"
#include "device_option.hpp"
#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"

#if VQM_CLI_GPU
#include "vqm/gpu/context.hpp"
#endif

namespace vqm::cli {

struct GltfOptions {
    std::string model;
    std::string out;                       // vqm skin: OUT.ply or OUT.obj
    bool obj = false;                      // OUT ends in .obj (any case), not .ply
    std::optional<std::string> animation;  // --animation NAME|INDEX|rest; default: the first clip
    double time = 0.0;                     // --time SECONDS
    bool loop = false;                     // --loop
    std::int32_t skin = 0;                 // --skin INDEX (vqm pose)
    std::size_t instances = 0;             // --instances K (vqm skin)
    double timeStep = 0.0;                 // --time-step DT (vqm skin --instances)
    bool timeStepGiven = false;
    DeviceChoice device;
    bool help = false;
};

// `skin`: true for vqm skin (OUT, --instances and --time-step allowed), false for vqm pose
// (--skin allowed). Every error is a usage error.
Result<GltfOptions> parseGltfOptions(std::span<const std::string_view> args, bool skin);

// The animation --animation names in `model` (an index, or a clip's name; "rest" or a model
// without animations: -1, the rest pose). Errc::invalid_argument (usage) when none matches.
Result<std::int32_t> resolveAnimation(const gltf::Model& model,
                                      const std::optional<std::string>& animation);

// What both commands do first: parse, --help, load the model, resolve --animation and --device.
// Returns nothing, with `code` set, when the command is over (help printed, or one error line
// written: usage 2, an unreadable or invalid model 1).
struct GltfCommandStart {
    GltfOptions options;
    gltf::Model model;
    std::int32_t animation = -1;
    gltf::TimeMode mode = gltf::TimeMode::clamp;
    DevicePlan plan;
};
std::optional<GltfCommandStart> startGltfCommand(std::span<const std::string_view> args, bool skin,
                                                 const StreamFds& fds, ExitCode& code);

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
std::string_view poseHelp();
std::string_view skinHelp();

}  // namespace vqm::cli
