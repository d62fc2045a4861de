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
#include "option_table.hpp"
#include "vqm/blending.hpp"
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

namespace {

constexpr std::string_view kPoseIntro =
    R"(Usage: vqm pose MODEL [--animation NAME|INDEX|rest] [--time SECONDS] [--loop]
                [--skin INDEX] [--device D]
       vqm pose MODEL --layer ANIM:TIME:WEIGHT [--layer ...] [--loop] [--skin INDEX] [--device D]

Poses the glTF 2.0 model MODEL (.gltf with external or embedded buffers, or .glb) at one time
of one animation and prints, as JSON on standard output, every joint of the skin: its name and
node index, its model-space transform as a VQM (v; q as [w, x, y, z]; M as three rows) and as the
equivalent 4x4 matrix (16 numbers, row-major), and its joint matrix global(joint) *
inverseBind(joint) (16 numbers, row-major), the matrix that skinning applies.

With --layer (up to 4) the pose is the blend of the layers' clips, each sampled at its own time
(ozz-animation's blending): per node, translations and M averaged with the weights over their
sum, rotations summed in the first weighted layer's hemisphere and normalised, the rest pose
where every weight is 0. The JSON then holds "layers" (index, name, time, sampledTime, weight)
and "animation" is null.

Options:
)";

constexpr std::string_view kPoseOutro = R"(
Sampling follows glTF: LINEAR (rotations by shortest-arc slerp), STEP and CUBICSPLINE. The
transform of the skinned mesh's own node is ignored, as the glTF specification requires.

Exit status: 0 success; 1 an unreadable or invalid model (one line says why); 2 bad usage.
)";

constexpr std::string_view kSkinIntro =
    R"(Usage: vqm skin MODEL OUT.ply|OUT.obj [--animation NAME|INDEX|rest] [--time SECONDS]
                [--loop] [--method lbs|dqs] [--device D]
       vqm skin MODEL OUT.ply|OUT.obj --layer ANIM:TIME:WEIGHT [--layer ...] [...]
       vqm skin MODEL --instances K [--time-step DT] [--animation ...] [--loop] [--device D]

Poses the glTF 2.0 model MODEL at one time of one animation (as vqm pose) and skins every
skinned mesh primitive by linear blend skinning: positions, and normals by the inverse transpose
of each joint matrix (correct under non-uniform and negative scale); with --method dqs by
dual-quaternion skinning with scale instead (on the CPU). The first form writes the
skinned primitives, concatenated, as one mesh (positions, normals where every primitive has
them, and triangles) to OUT, an ASCII PLY or a Wavefront OBJ by its extension, through a
temporary file renamed into place when complete.

The second form poses K instances at times 0, DT, 2 DT, ... in one submission and skins them all,
and reports the throughput (vertices a second) on standard output; nothing is written.

Options:
)";

constexpr std::string_view kSkinOutro = R"(
The transform of the skinned mesh's own node is ignored (glTF 2.0, Skins): the output is in
scene space.

Exit status: 0 success; 1 an unreadable or invalid model (one line says why), a write error;
2 bad usage.
)";

Status setSeconds(double& out, std::string_view name, std::string_view v) {
    if (parseNumber(v.data(), v.data() + v.size(), out) != NumberParse::ok || !std::isfinite(out))
        return usage(std::string(name) + ": '" + printable(v) + "' is not a number of seconds");
    return {};
}

Status setSkinMethod(GltfOptions& o, std::string_view v) {
    static constexpr std::pair<std::string_view, SkinningMethod> kWords[] = {
        {"lbs", SkinningMethod::linear}, {"dqs", SkinningMethod::dualQuaternion}};
    return setChoice(o.method, "--method", v, kWords, "lbs or dqs");
}

Status setSkinIndex(GltfOptions& o, std::string_view v) {
    return setCount(
        o.skin, "--skin", v, [](std::uint64_t k) { return k <= 0x7fffffff; },
        "--skin: index too large");
}

// --layer, in both commands' tables.
constexpr OptionRow<GltfOptions> kLayerRow = {
    gltfRow("--layer", "ANIM:TIME:WEIGHT", "",
            "blend clip ANIM (a name or index) at TIME seconds with WEIGHT >= 0;\n"
            "repeat for up to 4 layers, weights over their sum (instead of\n"
            "--animation and --time)")
        .withRepeat(Repeat::allowed),
    setGltfLayer};

// vqm pose's options; --help lists them at column 26.
constexpr OptionRow<GltfOptions> kPoseOptions[] = {
    {gltfRow("--animation", "NAME|INDEX", "0",
             "the clip, by name or index (default: the first; 'rest': no animation,\n"
             "the nodes' own transforms)"),
     setGltfAnimation},
    {gltfRow("--time", "SECONDS", "0",
             "the time to sample (default 0), clamped to the clip's first and last\n"
             "key unless --loop"),
     setGltfTime},
    {gltfRow("--loop", "", "", "wrap the time into the clip instead of clamping it"),
     setFlag<GltfOptions, &GltfOptions::loop>},
    kLayerRow,
    {gltfRow("--skin", "INDEX", "0", "which skin's joints to print (default 0)"), setSkinIndex},
    {deviceOptionSpec("where the hierarchy is concatenated: cpu (the double-precision\n"
                      "reference), gpu or a Vulkan device (float; see vqm --help); auto takes\n"
                      "a real GPU when there is one"),
     setGltfDevice},
    {helpOptionSpec()},
};

// vqm skin's options; --help lists them at column 26.
constexpr OptionRow<GltfOptions> kSkinOptions[] = {
    {gltfRow("--animation", "NAME|INDEX", "0",
             "the clip, by name or index (default: the first; 'rest': the rest pose)"),
     setGltfAnimation},
    {gltfRow("--time", "SECONDS", "0",
             "the time to sample (default 0), clamped to the clip unless --loop"),
     setGltfTime},
    {gltfRow("--loop", "", "", "wrap times into the clip instead of clamping them"),
     setFlag<GltfOptions, &GltfOptions::loop>},
    kLayerRow,
    {gltfRow("--instances", "K", "", "skin K instances (at least 1) and report the speed"),
     setGltfInstances},
    {gltfRow("--time-step", "DT", "0",
             "with --instances: instance i is sampled at i * DT seconds (default 0)"),
     setGltfTimeStep},
    {gltfRow("--method", "lbs|dqs", "lbs",
             "how a vertex blends its joints: lbs, linear blend skinning (default),\n"
             "or dqs, dual quaternions with scale (the CPU reference: --device cpu\n"
             "or auto)"),
     setSkinMethod},
    {deviceOptionSpec("where posing and skinning run: cpu (the CPU reference, float), gpu\n"
                      "or a Vulkan device (see vqm --help); auto takes a real GPU when there\n"
                      "is one"),
     setGltfDevice},
    {helpOptionSpec()},
};

// MODEL (and OUT) after the options.
Status takeGltfPositionals(GltfOptions& o, std::span<const std::string_view> positional,
                           bool skin) {
    const std::size_t want = skin && o.instances == 0 ? 2 : 1;
    if (positional.size() != want)
        return usage(skin ? (o.instances == 0 ? "vqm skin needs MODEL and OUT (.ply or .obj), or "
                                                "MODEL and --instances K"
                                              : "vqm skin --instances takes MODEL alone")
                          : "vqm pose needs one MODEL");
    if (o.timeStepGiven && o.instances == 0) return usage("--time-step needs --instances");
    if (!o.layers.empty() && (o.animation || o.timeGiven))
        return usage("--layer replaces --animation and --time: give layers or one clip");
    if (o.method == SkinningMethod::dualQuaternion) {
        // The device kernel is linear blend skinning: dqs runs on the CPU reference.
        if (o.device.by == DeviceChoice::By::automatic) o.device.by = DeviceChoice::By::cpu;
        if (o.device.by != DeviceChoice::By::cpu)
            return usage(
                "--method dqs runs on the CPU (--device cpu or auto); the device kernel "
                "is linear blend skinning");
    }
    o.model = std::string(positional[0]);
    if (want == 2) {
        o.out = std::string(positional[1]);
        o.obj = endsWith(o.out, ".obj");
        if (!o.obj && !endsWith(o.out, ".ply"))
            return usage("OUT must end in .ply or .obj: '" + printable(o.out) + "'");
    }
    return {};
}

}  // namespace

Status setGltfAnimation(GltfOptions& o, std::string_view v) {
    o.animation = std::string(v);
    return {};
}
Status setGltfTime(GltfOptions& o, std::string_view v) {
    o.timeGiven = true;
    return setSeconds(o.time, "--time", v);
}
// ANIM:TIME:WEIGHT, split at the last two colons (a clip's name may hold colons).
Status setGltfLayer(GltfOptions& o, std::string_view v) {
    const auto bad = [&](const std::string& why) {
        return usage("--layer: '" + printable(v) + "' " + why + " (ANIM:TIME:WEIGHT)");
    };
    if (o.layers.size() == kMaxBlendLayers)
        return usage("--layer: at most " + std::to_string(kMaxBlendLayers) + " layers");
    const std::size_t w = v.rfind(':');
    const std::size_t t = w == std::string_view::npos || w == 0 ? w : v.rfind(':', w - 1);
    if (w == std::string_view::npos || t == std::string_view::npos || t == 0)
        return bad("lacks its TIME and WEIGHT");
    LayerOption layer;
    layer.animation = std::string(v.substr(0, t));
    const std::string_view time = v.substr(t + 1, w - t - 1), weight = v.substr(w + 1);
    if (parseNumber(time.data(), time.data() + time.size(), layer.time) != NumberParse::ok ||
        !std::isfinite(layer.time))
        return bad("has no number of seconds");
    if (parseNumber(weight.data(), weight.data() + weight.size(), layer.weight) !=
            NumberParse::ok ||
        !std::isfinite(layer.weight) || layer.weight < 0)
        return bad("has a weight that is not a finite number >= 0");
    o.layers.push_back(std::move(layer));
    return {};
}
Status setGltfInstances(GltfOptions& o, std::string_view v) {
    return setCount(
        o.instances, "--instances", v, [](std::uint64_t k) { return k != 0; },
        "--instances: at least 1");
}
Status setGltfTimeStep(GltfOptions& o, std::string_view v) {
    o.timeStepGiven = true;
    return setSeconds(o.timeStep, "--time-step", v);
}
Status setGltfDevice(GltfOptions& o, std::string_view v) {
    return setDeviceChoice(o.device, v);
}

Result<GltfOptions> parseGltfOptions(std::span<const std::string_view> args, bool skin) {
    GltfOptions o;
    CommandSyntax syntax;
    syntax.command = skin ? "skin" : "pose";
    syntax.unknownOption = skin ? "unknown option '%s' (see vqm skin --help)"
                                : "unknown option '%s' (see vqm pose --help)";
    auto parsed = skin ? parseOptions(syntax, kSkinOptions, args, o)
                       : parseOptions(syntax, kPoseOptions, args, o);
    if (!parsed) return parsed.error();
    if (parsed->help) {
        o.help = true;
        return o;
    }
    if (auto s = takeGltfPositionals(o, parsed->positional, skin); !s) return s.error();
    return o;
}

Result<std::int32_t> resolveAnimation(const gltf::Model& model,
                                      const std::optional<std::string>& animation,
                                      std::string_view option) {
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
    return usage(std::string(option) + ": '" + printable(*animation) +
                 "' names no animation of the model (" +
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
    return startGltfCommand(std::move(*options), fds, code);
}

std::optional<GltfCommandStart> startGltfCommand(GltfOptions options, const StreamFds& fds,
                                                 ExitCode& code) {
    const auto fail = [&](const Error& e, ExitCode c) -> std::optional<GltfCommandStart> {
        reportError(fds.err, e.message);
        code = c;
        return std::nullopt;
    };
    GltfCommandStart start;
    start.options = std::move(options);
    auto model = gltf::load(start.options.model);
    if (!model) return fail(model.error(), ExitCode::failure);
    start.model = std::move(*model);
    auto animation = resolveAnimation(start.model, start.options.animation);
    if (!animation) return fail(animation.error(), ExitCode::usage);
    start.animation = *animation;
    for (const LayerOption& layer : start.options.layers) {
        auto a = resolveAnimation(start.model, layer.animation, "--layer");
        if (!a) return fail(a.error(), ExitCode::usage);
        start.layers.push_back({*a, layer.time, layer.weight});
    }
    if (!start.layers.empty()) start.animation = -1;  // the layers' clips, not one animation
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

namespace {

// Every node's model-space transform at the request, on the CPU (double) or the device
// (float); `deviceName` says which. Errors are one line, the model's path first where it is the
// model's fault.
Result<std::vector<VQMd>> poseModels(const GltfCommandStart& start, const StreamFds& fds,
                                     std::string& deviceName) {
    const gltf::PoseRequest request{start.animation, start.options.time};
    deviceName = "cpu reference (double)";
    const std::string& path = start.options.model;
    if (start.plan.target == DevicePlan::Target::cpu) {
        auto pose = start.layers.empty() ? gltf::poseNodes(start.model, request, start.mode)
                                         : gltf::poseNodes(start.model, start.layers, start.mode);
        if (!pose) return makeError(pose.error().code, path + ": " + pose.error().message);
        return std::move(pose->models);
    }
    auto device = openGltfDevice(start.plan, fds);
    if (!device) return device.error();
    std::vector<VQMd> models;
#if VQM_CLI_GPU
    deviceName = device->name + " (float)";
    std::vector<VQM> locals(start.model.nodes.size()), out(start.model.nodes.size());
    if (auto s = start.layers.empty()
                     ? gltf::poseNodesGpu(*device->context, start.model, std::span(&request, 1),
                                          start.mode, locals, out)
                     : gltf::poseLayersGpu(*device->context, start.model, start.layers, 1, 0.0,
                                           start.mode, locals, out);
        !s)
        return makeError(s.error().code, path + ": " + s.error().message);
    for (const VQM& t : out) models.push_back(t.cast<double>());
    device->context.reset();  // messages while it is destroyed count too
#endif
    if (auto s = device->validationStatus(); !s) return s.error();
    return models;
}

// The JSON vqm pose prints.
nlohmann::json poseJson(const GltfCommandStart& start, const std::vector<VQMd>& models,
                        const std::string& deviceName) {
    const GltfOptions& options = start.options;
    const gltf::Model& model = start.model;
    const gltf::Skin& skin = model.skins[static_cast<std::size_t>(options.skin)];
    nlohmann::json out;
    out["model"] = options.model;
    out["skin"] = {{"index", options.skin}, {"name", skin.name}, {"joints", skin.joints.size()}};
    if (start.animation >= 0) {
        const gltf::Animation& a = model.animations[static_cast<std::size_t>(start.animation)];
        out["animation"] = {{"index", start.animation},
                            {"name", a.name},
                            {"start", a.start},
                            {"end", a.end},
                            {"time", options.time},
                            {"sampledTime", gltf::clipTime(a, options.time, start.mode)},
                            {"mode", options.loop ? "loop" : "clamp"}};
    } else {
        out["animation"] = nullptr;
    }
    if (!start.layers.empty()) {  // --layer: the clips and weights instead of one animation
        out["layers"] = nlohmann::json::array();
        for (const gltf::PoseLayer& l : start.layers) {
            nlohmann::json layer = {{"index", l.animation}, {"time", l.time}, {"weight", l.weight}};
            if (l.animation >= 0) {
                const gltf::Animation& a = model.animations[static_cast<std::size_t>(l.animation)];
                layer["name"] = a.name;
                layer["sampledTime"] = gltf::clipTime(a, l.time, start.mode);
            }
            out["layers"].push_back(layer);
        }
        out["mode"] = options.loop ? "loop" : "clamp";
    }
    out["device"] = deviceName;
    if (options.device.by == DeviceChoice::By::automatic) out["deviceChoice"] = start.plan.why;
    out["joints"] = nlohmann::json::array();
    for (std::size_t j = 0; j < skin.joints.size(); ++j) {
        const std::size_t node = static_cast<std::size_t>(skin.joints[j]);
        const VQMd& g = models[node];
        nlohmann::json M = nlohmann::json::array();
        for (int r = 0; r < 3; ++r) M.push_back({g.M()[0][r], g.M()[1][r], g.M()[2][r]});
        out["joints"].push_back(
            {{"joint", j},
             {"name", model.nodes[node].name},
             {"node", node},
             {"v", {g.v().x, g.v().y, g.v().z}},
             {"q", {g.q().w, g.q().x, g.q().y, g.q().z}},
             {"M", M},
             {"matrix", rowMajor(g.toMatrix())},
             {"jointMatrix", rowMajor(gltf::jointMatrix(model, options.skin, j, g))}});
    }
    return out;
}

}  // namespace

ExitCode poseCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    ExitCode code = ExitCode::success;
    auto start = startGltfCommand(args, false, fds, code);
    if (!start) return code;
    if (auto s = gltf::checkSkin(start->model, start->options.skin); !s) {
        reportError(fds.err, start->options.model + ": " + s.error().message);
        return ExitCode::failure;
    }
    std::string deviceName;
    auto models = poseModels(*start, fds, deviceName);
    if (!models) {
        reportError(fds.err, models.error().message);
        return ExitCode::failure;
    }
    const nlohmann::json out = poseJson(*start, *models, deviceName);
    for (const std::string& w : start->model.warnings) reportError(fds.err, "warning: " + w);
    return writeText(fds, out.dump(2) + "\n");
}

std::string_view poseHelp() {
    static const std::string text =
        std::string(kPoseIntro) + formatOptions(kPoseOptions, 26) + std::string(kPoseOutro);
    return text;
}

std::string_view skinHelp() {
    static const std::string text =
        std::string(kSkinIntro) + formatOptions(kSkinOptions, 26) + std::string(kSkinOutro);
    return text;
}

}  // namespace vqm::cli
