// Opening the engine --device chooses, with the EngineOptions of the command line.
#include <cstdlib>
#include <cstring>
#include <string>

#include "engines.hpp"
#include "option_table.hpp"

#if VQM_CLI_GPU
#include "gpu_engine.hpp"
#endif

namespace vqm::cli {

bool vulkanBuilt() {
    return VQM_CLI_GPU != 0;
}

bool validationRequested() {
    const char* v = std::getenv("VQM_VALIDATION");
    return v != nullptr && *v != '\0' && std::strcmp(v, "0") != 0;
}

Status setEngineForm(EngineOptions& options, std::string_view value) {
    using Form = EngineOptions::Form;
    static constexpr std::pair<std::string_view, Form> kWords[] = {
        {"affine", Form::affine}, {"quaternion", Form::quaternion}};
    return setChoice(options.form, "--form", value, kWords, "affine or quaternion");
}

Result<std::unique_ptr<PointEngine>> openEngine(const DevicePlan& plan,
                                                const std::shared_ptr<ValidationSink>& sink,
                                                const EngineOptions& options) {
    if (plan.target == DevicePlan::Target::cpu) return makeNativeEngine();
#if VQM_CLI_GPU
    gpu::ContextOptions contextOptions;
    if (options.chunkBytes != 0) contextOptions.chunkBytes = options.chunkBytes;
    auto context = openVulkanContext(plan.index, sink, contextOptions);
    if (!context) return context.error();
    return makeGpuEngine(std::move(*context), sink, options);
#else
    (void)sink;
    (void)options;
    return makeError(Errc::unsupported, "this vqm was built without Vulkan (VQM_BUILD_GPU=OFF)");
#endif
}

std::optional<std::string> OpenedEngine::validationFailure() const {
    if (!sink || sink->count.load() == 0) return std::nullopt;
    return "the Vulkan validation layer reported " + std::to_string(sink->count.load()) +
           " message(s)";
}

std::variant<OpenedEngine, OpenFailure> chooseAndOpenEngine(const DeviceChoice& choice,
                                                            const EngineOptions& options,
                                                            int errFd) {
    const DeviceInventory inventory =
        choice.by == DeviceChoice::By::cpu ? DeviceInventory{} : probeDevices();
    auto plan = chooseDevice(choice, inventory);
    if (!plan)
        return OpenFailure{plan.error().message, plan.error().code == Errc::invalid_argument
                                                     ? ExitCode::usage
                                                     : ExitCode::failure};
    OpenedEngine opened;
    opened.plan = std::move(*plan);
    if (validationRequested() && opened.plan.target == DevicePlan::Target::vulkan) {
        opened.sink = std::make_shared<ValidationSink>();
        opened.sink->errFd = errFd;
    }
    auto engine = openEngine(opened.plan, opened.sink, options);
    if (!engine) return OpenFailure{engine.error().message, ExitCode::failure};
    opened.engine = std::move(*engine);
    return opened;
}

std::optional<OpenedEngine> openCommandEngine(const DeviceChoice& choice,
                                              const EngineOptions& options, int errFd,
                                              ExitCode& code) {
    auto opened = chooseAndOpenEngine(choice, options, errFd);
    if (auto* failed = std::get_if<OpenFailure>(&opened)) {
        reportError(errFd, failed->message);
        code = failed->code;
        return std::nullopt;
    }
    return std::move(std::get<OpenedEngine>(opened));
}

}  // namespace vqm::cli
