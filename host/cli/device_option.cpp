#include "device_option.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <limits>

namespace vqm::cli {
namespace {

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

bool realGpu(DeviceCandidate::Type t) {
    using T = DeviceCandidate::Type;
    return t == T::discrete || t == T::integrated || t == T::virtual_gpu;
}

// discrete > integrated > virtual > cpu > other, as vqm::gpu::DeviceSelector::best().
int rank(DeviceCandidate::Type t) {
    using T = DeviceCandidate::Type;
    switch (t) {
        case T::discrete:
            return 4;
        case T::integrated:
            return 3;
        case T::virtual_gpu:
            return 2;
        case T::cpu:
            return 1;
        case T::other:
            return 0;
    }
    return 0;
}

// "2 Vulkan devices: [0] ... (cpu); [1] ... (discrete)" on one line.
std::string deviceList(const DeviceInventory& inv) {
    if (!inv.vulkanBuilt) return "this vqm was built without Vulkan (VQM_BUILD_GPU=OFF)";
    if (inv.vulkanError) return *inv.vulkanError;
    std::string s = std::to_string(inv.devices.size()) +
                    (inv.devices.size() == 1 ? " Vulkan device: " : " Vulkan devices: ");
    for (std::size_t i = 0; i < inv.devices.size(); ++i)
        s += (i ? "; " : "") + describeCandidate(inv.devices[i]);
    return s;
}

// The best usable device, or null.
const DeviceCandidate* best(const DeviceInventory& inv, bool realOnly) {
    const DeviceCandidate* b = nullptr;
    for (const auto& d : inv.devices) {
        if (!d.refusal.empty() || (realOnly && !realGpu(d.type))) continue;
        if (b == nullptr || rank(d.type) > rank(b->type)) b = &d;
    }
    return b;
}

Result<DevicePlan> vulkanPlan(const DeviceCandidate& d, std::string why) {
    if (!d.refusal.empty())
        return makeError(Errc::device,
                         "Vulkan device " + describeCandidate(d) + ", cannot run vqm");
    return DevicePlan{DevicePlan::Target::vulkan, d.index, std::move(why)};
}

}  // namespace

std::string DeviceChoice::text() const {
    switch (by) {
        case By::automatic:
            return "auto";
        case By::cpu:
            return "cpu";
        case By::gpu:
            return "gpu";
        case By::index:
            return std::to_string(index);
        case By::name:
            return name;
    }
    return "";
}

Result<DeviceChoice> parseDeviceChoice(std::string_view value) {
    DeviceChoice c;
    if (value.empty())
        return usage("--device needs a value: auto, cpu, gpu, a device index or a name");
    if (value == "auto") return c;
    if (value == "cpu") {
        c.by = DeviceChoice::By::cpu;
        return c;
    }
    if (value == "gpu") {
        c.by = DeviceChoice::By::gpu;
        return c;
    }
    if (std::all_of(value.begin(), value.end(), [](char ch) { return ch >= '0' && ch <= '9'; })) {
        std::uint32_t i = 0;
        const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), i);
        if (ec != std::errc() || ptr != value.data() + value.size())
            return usage("--device: index '" + printable(value) + "' is out of range");
        c.by = DeviceChoice::By::index;
        c.index = i;
        return c;
    }
    if (std::all_of(value.begin(), value.end(), [](char ch) { return ch == ' ' || ch == '\t'; }))
        return usage(
            "--device: a blank name matches every device; give auto, cpu, gpu, an "
            "index or part of a name");
    c.by = DeviceChoice::By::name;
    c.name = std::string(value);
    return c;
}

namespace {

// The rows of the shared --device paragraph (help only: the option itself is deviceOptionSpec).
constexpr OptionSpec kDeviceValues[] = {
    helpRow("--device auto",
            "(default) a real Vulkan GPU (discrete, integrated or virtual) when there\n"
            "is one; where the only Vulkan device is a software one (lavapipe) or\n"
            "there is none, the native CPU path, which is faster than lavapipe here"),
    helpRow("--device cpu",
            "the native CPU path: every core, vectorised (AVX2/AVX-512 when present)"),
    helpRow("--device gpu",
            "the Vulkan path on the best Vulkan device (lavapipe where it is the\n"
            "only one)"),
    helpRow("--device INDEX", "the Vulkan device with that index (vqm devices lists them)"),
    helpRow("--device NAME", "the Vulkan device whose name contains NAME, ignoring case"),
};

}  // namespace

std::string_view deviceOptionHelp() {
    static const std::string text = "Device option:\n" + formatOptions(kDeviceValues, 25) +
                                    "An INDEX or NAME that matches no device (or a NAME that "
                                    "matches several) is bad usage (exit 2);\n"
                                    "gpu on a machine without a usable Vulkan device is a failure "
                                    "(exit 1). VQM_VALIDATION=1 in the\n"
                                    "environment enables the Khronos validation layer, and any "
                                    "validation message is an error.\n";
    return text;
}

const char* candidateTypeName(DeviceCandidate::Type type) noexcept {
    using T = DeviceCandidate::Type;
    switch (type) {
        case T::discrete:
            return "discrete";
        case T::integrated:
            return "integrated";
        case T::virtual_gpu:
            return "virtual";
        case T::cpu:
            return "cpu";
        case T::other:
            return "other";
    }
    return "other";
}

std::string describeCandidate(const DeviceCandidate& d) {
    std::string s =
        "[" + std::to_string(d.index) + "] " + d.name + " (" + candidateTypeName(d.type) + ")";
    if (!d.refusal.empty()) s += ": refused, " + d.refusal;
    return s;
}

Result<DevicePlan> chooseDevice(const DeviceChoice& choice, const DeviceInventory& inv) {
    using By = DeviceChoice::By;
    using Target = DevicePlan::Target;
    if (choice.by == By::cpu)
        return DevicePlan{Target::cpu, 0, "--device cpu: the native CPU path"};

    if (choice.by == By::automatic) {
        if (!inv.vulkanBuilt)
            return DevicePlan{Target::cpu, 0,
                              "auto: the CPU path (this vqm was built without Vulkan)"};
        if (inv.vulkanError)
            return DevicePlan{Target::cpu, 0,
                              "auto: the CPU path, no Vulkan device (" + *inv.vulkanError + ")"};
        if (const DeviceCandidate* g = best(inv, true))
            return DevicePlan{Target::vulkan, g->index,
                              "auto: Vulkan device " + describeCandidate(*g) + ", a real GPU"};
        const auto usable =
            std::count_if(inv.devices.begin(), inv.devices.end(),
                          [](const DeviceCandidate& d) { return d.refusal.empty(); });
        if (const DeviceCandidate* s = best(inv, false))
            return DevicePlan{
                Target::cpu, 0,
                "auto: the CPU path; the only usable Vulkan device" +
                    std::string(usable > 1 ? "s are software ones, " : " is a software one, ") +
                    describeCandidate(*s) + ", and the native CPU path is faster than it here"};
        return DevicePlan{Target::cpu, 0,
                          "auto: the CPU path, no usable Vulkan device (" + deviceList(inv) + ")"};
    }

    // gpu, INDEX, NAME: Vulkan or nothing.
    const std::string asked = "--device " + choice.text();
    if (!inv.vulkanBuilt)
        return makeError(Errc::unsupported,
                         asked +
                             ": this vqm was built without Vulkan (VQM_BUILD_GPU=OFF); "
                             "use --device cpu or auto");
    if (inv.vulkanError) return makeError(Errc::device, asked + ": " + *inv.vulkanError);

    if (choice.by == By::gpu) {
        const DeviceCandidate* b = best(inv, false);
        if (b == nullptr)
            return makeError(Errc::device, asked + ": no usable Vulkan device; " + deviceList(inv));
        return vulkanPlan(*b, asked + ": the best Vulkan device, " + describeCandidate(*b));
    }
    if (choice.by == By::index) {
        for (const auto& d : inv.devices)
            if (d.index == choice.index) {
                if (!d.refusal.empty())
                    return makeError(Errc::device, asked + ": " + describeCandidate(d));
                return vulkanPlan(d, asked + ": Vulkan device " + describeCandidate(d));
            }
        return usage(asked + ": no Vulkan device has index " + std::to_string(choice.index) + "; " +
                     deviceList(inv));
    }
    // By::name: a case-insensitive substring.
    const std::string want = lower(choice.name);
    std::vector<const DeviceCandidate*> hits;
    for (const auto& d : inv.devices)
        if (lower(d.name).find(want) != std::string::npos) hits.push_back(&d);
    if (hits.empty())
        return usage(asked + ": no Vulkan device name contains '" + printable(choice.name) + "'; " +
                     deviceList(inv));
    if (hits.size() > 1)
        return usage(asked + ": '" + printable(choice.name) + "' matches " +
                     std::to_string(hits.size()) + " devices, give an index instead; " +
                     deviceList(inv));
    if (!hits[0]->refusal.empty())
        return makeError(Errc::device, asked + ": " + describeCandidate(*hits[0]));
    return vulkanPlan(*hits[0], asked + ": Vulkan device " + describeCandidate(*hits[0]));
}

}  // namespace vqm::cli
