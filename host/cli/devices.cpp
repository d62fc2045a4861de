// Probing the machine for --device, and `vqm devices`.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "engines.hpp"
#include "vqm/native.hpp"

#if VQM_CLI_GPU
#include "gpu_engine.hpp"
#include "vqm/gpu/context.hpp"
#endif

namespace vqm::cli {
namespace {

#if VQM_CLI_GPU
DeviceCandidate::Type candidateType(gpu::DeviceType t) {
    using T = DeviceCandidate::Type;
    switch (t) {
        case gpu::DeviceType::discrete:
            return T::discrete;
        case gpu::DeviceType::integrated:
            return T::integrated;
        case gpu::DeviceType::virtual_gpu:
            return T::virtual_gpu;
        case gpu::DeviceType::cpu:
            return T::cpu;
        case gpu::DeviceType::other:
            return T::other;
    }
    return T::other;
}

std::string versionText(std::uint32_t v) {
    return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) +
           "." + std::to_string(VK_API_VERSION_PATCH(v));
}

std::string bytesText(std::uint64_t b) {
    char buf[64];
    if (b >= (std::uint64_t(1) << 30))
        std::snprintf(buf, sizeof buf, "%.1f GiB", double(b) / double(std::uint64_t(1) << 30));
    else
        std::snprintf(buf, sizeof buf, "%.1f MiB", double(b) / double(1 << 20));
    return buf;
}

// The detailed listing of one device for `vqm devices`.
std::string deviceDetails(const gpu::DeviceInfo& d) {
    std::string s = "[" + std::to_string(d.index) + "] " + d.name + "\n";
    auto field = [&](const char* key, const std::string& value) {
        char head[40];
        std::snprintf(head, sizeof head, "    %-26s", key);
        s += head + value + "\n";
    };
    field("type:", std::string(gpu::deviceTypeName(d.type)) +
                       (d.type == gpu::DeviceType::cpu ? " (a software device)" : ""));
    field("driver:", d.driverName.empty()
                         ? std::string("(not reported)")
                         : d.driverName + (d.driverInfo.empty() ? "" : ", " + d.driverInfo));
    field("Vulkan API:", versionText(d.apiVersion));
    std::string heaps;
    for (std::size_t i = 0; i < d.heaps.size(); ++i)
        heaps += (i ? "; " : "") + std::to_string(i) + ": " + bytesText(d.heaps[i].bytes) +
                 (d.heaps[i].deviceLocal ? " device-local" : " host");
    field("memory heaps:", heaps.empty() ? std::string("none") : heaps);
    field("maxStorageBufferRange:", std::to_string(d.maxStorageBufferRange) + " bytes");
    field("maxComputeWorkGroupCount:", std::to_string(d.maxComputeWorkGroupCountX) + " (x)");
    field("unified memory:", d.unifiedMemory ? "yes (jobs write and read device memory directly)"
                                             : "no (jobs stage through copies)");
    field("usable:", d.refusal.empty() ? std::string("yes") : "no, refused: " + d.refusal);
    return s;
}
#endif

}  // namespace

DeviceInventory probeDevices() {
    DeviceInventory inv;
#if VQM_CLI_GPU
    auto devices = gpu::Context::enumerateDevices();
    if (!devices) {
        inv.vulkanError = devices.error().message;
        return inv;
    }
    for (const auto& d : *devices)
        inv.devices.push_back({d.index, d.name, candidateType(d.type), d.refusal});
#else
    inv.vulkanBuilt = false;
#endif
    return inv;
}

std::string_view devicesHelp() {
    return R"(Usage: vqm devices [--device auto|cpu|gpu|INDEX|NAME]

Lists the Vulkan devices of this machine (index, name, type, driver, Vulkan API version, memory
heaps, maxStorageBufferRange, maxComputeWorkGroupCount, whether memory is unified, and why a
device is refused), the native CPU path, and which device --device auto chooses and why. With
--device, also what that choice resolves to (exit 2 for an index or name that matches no
device, 1 for a choice this machine cannot run).
)";
}

ExitCode devicesCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    struct DevicesOptions {
        DeviceChoice device;
        bool given = false;
    } options;
    static constexpr OptionRow<DevicesOptions> kRows[] = {
        {deviceOptionSpec(), [](DevicesOptions& o, std::string_view v) {
             o.given = true;
             return setDeviceChoice(o.device, v);
         }}};
    CommandSyntax syntax;
    syntax.command = "devices";
    syntax.unknownOption = syntax.refusePositional =
        "devices: unexpected argument '%s' (see vqm devices --help)";
    auto parsed = parseOptions(syntax, kRows, args, options);
    if (!parsed) {
        reportError(fds.err, parsed.error().message);
        return ExitCode::usage;
    }
    if (parsed->help) return writeText(fds, devicesHelp());

    std::string out;
#if VQM_CLI_GPU
    auto devices = gpu::Context::enumerateDevices();
    DeviceInventory inv;
    if (!devices) {
        inv.vulkanError = devices.error().message;
        out += "Vulkan devices: none (" + devices.error().message + ")\n";
    } else {
        out += "Vulkan devices: " + std::to_string(devices->size()) + "\n";
        for (const auto& d : *devices) {
            out += deviceDetails(d);
            inv.devices.push_back({d.index, d.name, candidateType(d.type), d.refusal});
        }
    }
#else
    const DeviceInventory inv = probeDevices();
    out += "Vulkan devices: none (this vqm was built without Vulkan, VQM_BUILD_GPU=OFF)\n";
#endif
    out += std::string("CPU: native path ") + native::pathName(native::bestPath()) + ", " +
           std::to_string(native::defaultPool().threadCount()) + " threads\n";
    auto autoPlan = chooseDevice(DeviceChoice{}, inv);
    out += (autoPlan ? autoPlan->why : "auto: " + autoPlan.error().message) + "\n";
    std::optional<Error> failed;
    if (options.given && options.device.by != DeviceChoice::By::automatic) {
        auto plan = chooseDevice(options.device, inv);
        if (plan)
            out += plan->why + "\n";
        else
            failed = plan.error();
    }
    if (!writeAll(fds.out, out)) {
        reportError(fds.err, std::string("standard output: write failed: ") + std::strerror(errno));
        return ExitCode::failure;
    }
    if (failed) {
        reportError(fds.err, failed->message);
        return failed->code == Errc::invalid_argument ? ExitCode::usage : ExitCode::failure;
    }
    return ExitCode::success;
}

}  // namespace vqm::cli
