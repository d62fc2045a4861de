// The engines behind --device: the native CPU path and the Vulkan path, and how a command opens
// the one that --device chooses. No Vulkan type appears here, so that this header (and the CLI)
// builds with VQM_BUILD_GPU=OFF; the Vulkan engine itself is in gpu_engine.hpp.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>

#include "commands.hpp"
#include "device_option.hpp"
#include "vqm/result.hpp"

namespace vqm::cli {

// vqm::native::run of a TransformPointsJob in place on every core (the default pool).
// name(): "cpu native (avx2), 2 threads".
std::unique_ptr<PointEngine> makeNativeEngine();

// True when this vqm was built with Vulkan (VQM_BUILD_GPU=ON).
bool vulkanBuilt();

// This machine's Vulkan devices (a temporary instance), or why there are none.
DeviceInventory probeDevices();

// Whether VQM_VALIDATION is set to something other than "" or "0".
bool validationRequested();

// Validation messages seen by the engine a command opened. Every message is written to
// `errFd` as one "vqm: vulkan validation: ..." line as it arrives (possibly from a driver
// thread); the command fails when count > 0 once the engine is gone.
struct ValidationSink {
    int errFd = 2;
    std::atomic<unsigned> count{0};
};

// Opens the engine of `plan`: the native engine, or a Vulkan context on plan.index (created
// once, here, with options.chunkBytes) and the engine on it (with options' form and points per
// invocation). With `sink`, the context has the Khronos validation layer on and reports to it.
// Fails (Errc::device, Errc::unsupported) when the device cannot be opened or this build has no
// Vulkan.
Result<std::unique_ptr<PointEngine>> openEngine(const DevicePlan& plan,
                                                const std::shared_ptr<ValidationSink>& sink,
                                                const EngineOptions& options = {});

// What vqm apply and vqm transform open: the device --device chooses (probing Vulkan unless
// cpu), a validation sink on err when VQM_VALIDATION asks for one, and the engine on it.
struct OpenedEngine {
    DevicePlan plan;
    std::shared_ptr<ValidationSink> sink;
    std::unique_ptr<PointEngine> engine;

    // "the Vulkan validation layer reported N message(s)" once the sink has counted any.
    std::optional<std::string> validationFailure() const;
};
// On an error: its message and the exit code (usage for a --device that names no device).
struct OpenFailure {
    std::string message;
    ExitCode code = ExitCode::failure;
};
std::variant<OpenedEngine, OpenFailure> chooseAndOpenEngine(const DeviceChoice& choice,
                                                            const EngineOptions& options,
                                                            int errFd);
// The same for a command: on an error, writes its line to errFd, sets `code` and returns
// nothing.
std::optional<OpenedEngine> openCommandEngine(const DeviceChoice& choice,
                                              const EngineOptions& options, int errFd,
                                              ExitCode& code);

// `vqm devices [--device D]`: lists the Vulkan devices and what auto (or D) chooses, and why.
ExitCode devicesCommand(std::span<const std::string_view> args, const StreamFds& fds);
std::string_view devicesHelp();

}  // namespace vqm::cli
