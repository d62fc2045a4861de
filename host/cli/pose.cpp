// `vqm pose MODEL [--animation NAME|INDEX] [--time S] [--loop] [--skin INDEX] [--device D]`, and
// the option parsing it shares with `vqm skin`.
#include <cctype>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "engines.hpp"
#include "gltf_commands.hpp"
#include "number_text.hpp"
#include "vqm/jobs.hpp"

#if VQM_CLI_GPU
#include "gpu_engine.hpp"
#include "vqm/gltf/gpu_pose.hpp"
#endif

namespace vqm::cli {
namespace {

bool endsWith(const std::string& s, const char* suffix) {
    const std::size_t n = std::strlen(suffix);
    if (s.size() < n) return false;
    for (std::size_t i = 0; i < n; ++i)
        if (std::tolower(static_cast<unsigned char>(s[s.size() - n + i])) != suffix[i])
            return false;
    return true;
}

}  // namespace

Result<GltfOptions> parseGltfOptions(std::span<const std::string_view> args, bool skin) {
    GltfOptions o;
    DeviceOptionParser device;
    std::vector<std::string_view> positional;
    bool timeSeen = false, skinSeen = false, stepSeen = false;
    for (std::size_t i = 0; i < args.size();) {
        const auto matched = device.consume(args, i);
        if (!matched) return matched.error();
        if (*matched == Matched::yes) continue;
        const std::string_view arg = args[i];
        const std::size_t eq = arg.find('=');
        const std::string_view name = arg.substr(0, eq);
        std::string_view v;
        const auto value = [&]() -> Status {
            if (eq != std::string_view::npos)
                v = arg.substr(eq + 1);
            else if (i + 1 < args.size())
                v = args[++i];
            else
                return usage(std::string(name) + " needs a value");
            return {};
        };
        const auto number = [&](double& out, bool positive) -> Status {
            if (auto s = value(); !s) return s;
            if (parseNumber(v.data(), v.data() + v.size(), out) != NumberParse::ok ||
                !std::isfinite(out) || (positive && !(out > 0.0)))
                return usage(std::string(name) + ": '" + printable(v) + "' is not a " +
                             (positive ? "positive " : "") + "number of seconds");
            return {};
        };
        const auto count = [&](std::uint64_t& out) -> Status {
            if (auto s = value(); !s) return s;
            double d = 0;
            if (parseNumber(v.data(), v.data() + v.size(), d) != NumberParse::ok ||
                !(d >= 0 && d < 4294967296.0) || d != std::floor(d))
                return usage(std::string(name) + ": '" + printable(v) + "' is not a count");
            out = static_cast<std::uint64_t>(d);
            return {};
        };
        if (arg == "-h" || arg == "--help") {
            o.help = true;
            return o;
        } else if (name == "--animation") {
            if (o.animation) return usage("--animation given twice");
            if (auto s = value(); !s) return s.error();
            o.animation = std::string(v);
        } else if (name == "--time") {
            if (timeSeen) return usage("--time given twice");
            timeSeen = true;
            if (auto s = number(o.time, false); !s) return s.error();
        } else if (name == "--loop") {
            if (eq != std::string_view::npos) return usage("--loop takes no value");
            o.loop = true;
        } else if (name == "--skin" && !skin) {
            if (skinSeen) return usage("--skin given twice");
            skinSeen = true;
            std::uint64_t k = 0;
            if (auto s = count(k); !s) return s.error();
            if (k > 0x7fffffff) return usage("--skin: index too large");
            o.skin = static_cast<std::int32_t>(k);
        } else if (name == "--instances" && skin) {
            if (o.instances != 0) return usage("--instances given twice");
            std::uint64_t k = 0;
            if (auto s = count(k); !s) return s.error();
            if (k == 0) return usage("--instances: at least 1");
            o.instances = static_cast<std::size_t>(k);
        } else if (name == "--time-step" && skin) {
            if (stepSeen) return usage("--time-step given twice");
            stepSeen = true;
            if (auto s = number(o.timeStep, false); !s) return s.error();
        } else if (looksLikeOption(arg)) {
            return usage("unknown option '" + printable(arg) + "' (see vqm " +
                         (skin ? "skin" : "pose") + " --help)");
        } else {
            positional.push_back(arg);
        }
        ++i;
    }
    o.device = device.choice();
    const std::size_t want = skin && o.instances == 0 ? 2 : 1;
    if (positional.size() != want)
        return usage(skin ? (o.instances == 0 ? "vqm skin needs MODEL and OUT (.ply or .obj), or "
                                                "MODEL and --instances K"
                                              : "vqm skin --instances takes MODEL alone")
                          : "vqm pose needs one MODEL");
    if (stepSeen && o.instances == 0) return usage("--time-step needs --instances");
    o.model = std::string(positional[0]);
    if (want == 2) {
        o.out = std::string(positional[1]);
        o.obj = endsWith(o.out, ".obj");
        if (!o.obj && !endsWith(o.out, ".ply"))
            return usage("OUT must end in .ply or .obj: '" + printable(o.out) + "'");
    }
    return o;
}

Result<std::int32_t> resolveAnimation(const gltf::Model& model,
                                      const std::optional<std::string>& animation) {
    if (!animation) return model.animations.empty() ? -1 : 0;
    if (*animation == "rest") return -1;
    for (std::size_t a = 0; a < model.animations.size(); ++a)
        if (model.animations[a].name == *animation) return static_cast<std::int32_t>(a);
    double d = 0;
    if (parseNumber(animation->data(), animation->data() + animation->size(), d) ==
            NumberParse::ok &&
        d >= 0 && d == std::floor(d) && d < static_cast<double>(model.animations.size()))
        return static_cast<std::int32_t>(d);
    std::string names;
    for (std::size_t a = 0; a < model.animations.size(); ++a)
        names += (a ? ", " : "") + std::to_string(a) +
                 (model.animations[a].name.empty() ? "" : " '" + model.animations[a].name + "'");
    return usage("--animation: '" + printable(*animation) + "' names no animation of the model (" +
                 (names.empty() ? std::string("it has none") : "it has " + names) +
                 "; 'rest' is the rest pose)");
}

namespace {

nlohmann::json rowMajor(const Mat4<double>& m) {
    nlohmann::json a = nlohmann::json::array();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) a.push_back(m[c][r]);
    return a;
}

}  // namespace

std::optional<GltfCommandStart> startGltfCommand(std::span<const std::string_view> args, bool skin,
                                                 const StreamFds& fds, ExitCode& code) {
    const auto fail = [&](const Error& e, ExitCode c) -> std::optional<GltfCommandStart> {
        reportError(fds.err, e.message);
        code = c;
        return std::nullopt;
    };
    auto options = parseGltfOptions(args, skin);
    if (!options) return fail(options.error(), ExitCode::usage);
    if (options->help) {
        code = writeText(fds, skin ? skinHelp() : poseHelp());
        return std::nullopt;
    }
    GltfCommandStart start;
    start.options = std::move(*options);
    auto model = gltf::load(start.options.model);
    if (!model) return fail(model.error(), ExitCode::failure);
    start.model = std::move(*model);
    auto animation = resolveAnimation(start.model, start.options.animation);
    if (!animation) return fail(animation.error(), ExitCode::usage);
    start.animation = *animation;
    start.mode = start.options.loop ? gltf::TimeMode::loop : gltf::TimeMode::clamp;
    const DeviceInventory inventory =
        start.options.device.by == DeviceChoice::By::cpu ? DeviceInventory{} : probeDevices();
    auto plan = chooseDevice(start.options.device, inventory);
    if (!plan)
        return fail(plan.error(), plan.error().code == Errc::invalid_argument ? ExitCode::usage
                                                                              : ExitCode::failure);
    start.plan = std::move(*plan);
    return start;
}

Status GltfDevice::validationStatus() const {
    if (sink && sink->count.load() != 0)
        return makeError(Errc::device, "the Vulkan validation layer reported " +
                                           std::to_string(sink->count.load()) + " message(s)");
    return {};
}

Result<GltfDevice> openGltfDevice(const DevicePlan& plan, const StreamFds& fds) {
    GltfDevice d;
    if (plan.target == DevicePlan::Target::cpu) return d;
#if VQM_CLI_GPU
    if (validationRequested()) {
        d.sink = std::make_shared<ValidationSink>();
        d.sink->errFd = fds.err;
    }
    auto context = openVulkanContext(plan.index, d.sink);
    if (!context) return context.error();
    d.name = gpuDeviceLabel(context->deviceInfo());
    d.context.emplace(std::move(*context));
    return d;
#else
    (void)fds;
    return makeError(Errc::unsupported, "this vqm was built without Vulkan (VQM_BUILD_GPU=OFF)");
#endif
}

ExitCode poseCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    ExitCode code = ExitCode::success;
    auto start = startGltfCommand(args, false, fds, code);
    if (!start) return code;
    const GltfOptions* options = &start->options;
    const gltf::Model* model = &start->model;
    const std::int32_t* animation = &start->animation;
    const DevicePlan* plan = &start->plan;
    if (auto s = gltf::checkSkin(*model, options->skin); !s) {
        reportError(fds.err, options->model + ": " + s.error().message);
        return ExitCode::failure;
    }
    const gltf::TimeMode mode = start->mode;
    const gltf::PoseRequest request{*animation, options->time};
    std::vector<VQMd> models;
    std::string deviceName = "cpu reference (double)";
    if (plan->target == DevicePlan::Target::cpu) {
        auto pose = gltf::poseNodes(*model, request, mode);
        if (!pose) {
            reportError(fds.err, options->model + ": " + pose.error().message);
            return ExitCode::failure;
        }
        models = std::move(pose->models);
    } else {
        auto device = openGltfDevice(*plan, fds);
        if (!device) {
            reportError(fds.err, device.error().message);
            return ExitCode::failure;
        }
#if VQM_CLI_GPU
        deviceName = device->name + " (float)";
        std::vector<VQM> locals(model->nodes.size()), out(model->nodes.size());
        if (auto s = gltf::poseNodesGpu(*device->context, *model, std::span(&request, 1), mode,
                                        locals, out);
            !s) {
            reportError(fds.err, options->model + ": " + s.error().message);
            return ExitCode::failure;
        }
        for (const VQM& t : out) models.push_back(t.cast<double>());
        device->context.reset();  // messages while it is destroyed count too
#endif
        if (auto s = device->validationStatus(); !s) {
            reportError(fds.err, s.error().message);
            return ExitCode::failure;
        }
    }

    const gltf::Skin& skin = model->skins[static_cast<std::size_t>(options->skin)];
    nlohmann::json out;
    out["model"] = options->model;
    out["skin"] = {{"index", options->skin}, {"name", skin.name}, {"joints", skin.joints.size()}};
    if (*animation >= 0) {
        const gltf::Animation& a = model->animations[static_cast<std::size_t>(*animation)];
        out["animation"] = {{"index", *animation},
                            {"name", a.name},
                            {"start", a.start},
                            {"end", a.end},
                            {"time", options->time},
                            {"sampledTime", gltf::clipTime(a, options->time, mode)},
                            {"mode", options->loop ? "loop" : "clamp"}};
    } else {
        out["animation"] = nullptr;
    }
    out["device"] = deviceName;
    if (auto why = plan->why; options->device.by == DeviceChoice::By::automatic)
        out["deviceChoice"] = why;
    out["joints"] = nlohmann::json::array();
    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
        const std::size_t node = static_cast<std::size_t>(skin.joints[j]);
        const VQMd& g = models[node];
        nlohmann::json M = nlohmann::json::array();
        for (int r = 0; r < 3; ++r) M.push_back({g.M()[0][r], g.M()[1][r], g.M()[2][r]});
        out["joints"].push_back(
            {{"joint", j},
             {"name", model->nodes[node].name},
             {"node", node},
             {"v", {g.v().x, g.v().y, g.v().z}},
             {"q", {g.q().w, g.q().x, g.q().y, g.q().z}},
             {"M", M},
             {"matrix", rowMajor(g.toMatrix())},
             {"jointMatrix", rowMajor(gltf::jointMatrix(*model, options->skin, j, g))}});
    }
    for (const std::string& w : model->warnings) reportError(fds.err, "warning: " + w);
    return writeText(fds, out.dump(2) + "\n");
}

std::string_view poseHelp() {
    return R"(Usage: vqm pose MODEL [--animation NAME|INDEX|rest] [--time SECONDS] [--loop]
                [--skin INDEX] [--device D]

Poses the glTF 2.0 model MODEL (.gltf with external or embedded buffers, or .glb) at one time
of one animation and prints, as JSON on standard output, every joint of the skin: its name and
node index, its model-space transform as a VQM (v; q as [w, x, y, z]; M as three rows) and as the
equivalent 4x4 matrix (16 numbers, row-major), and its joint matrix global(joint) *
inverseBind(joint) (16 numbers, row-major), the matrix that skinning applies.

Options:
  --animation NAME|INDEX  the clip, by name or index (default: the first; 'rest': no animation,
                          the nodes' own transforms)
  --time SECONDS          the time to sample (default 0), clamped to the clip's first and last
                          key unless --loop
  --loop                  wrap the time into the clip instead of clamping it
  --skin INDEX            which skin's joints to print (default 0)
  --device D              where the hierarchy is concatenated: cpu (the double-precision
                          reference), gpu or a Vulkan device (float; see vqm --help); auto takes
                          a real GPU when there is one
  -h, --help              this help

Sampling follows glTF: LINEAR (rotations by shortest-arc slerp), STEP and CUBICSPLINE. The
transform of the skinned mesh's own node is ignored, as the glTF specification requires.

Exit status: 0 success; 1 an unreadable or invalid model (one line says why); 2 bad usage.
)";
}

}  // namespace vqm::cli
