// `vqm render MODEL OUT.png [--animation ...] [--time S] [--loop] [--instances K] [--time-step DT]
// [--size WxH] [--view EX,EY,EZ,TX,TY,TZ] [--fov DEG] [--frames F] [--device D]`: a thin command
// over host/render (vqm::render), which opens its own Vulkan instance and device as an engine
// would. The options pose and skin share are their rows' setters (gltf_commands.hpp).
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "engines.hpp"
#include "gltf_commands.hpp"
#include "option_table.hpp"

#if VQM_CLI_RENDER
#include <atomic>
#include <memory>
#include <vector>

#include "vqm/gltf/pose.hpp"
#include "vqm/gpu/context.hpp"
#include "vqm/gpu/skinning.hpp"
#include "vqm/render/crowd.hpp"
#include "vqm/render/options.hpp"
#include "vqm/render/renderer.hpp"
#endif

namespace vqm::cli {
namespace {

constexpr std::string_view kRenderIntro =
    R"(Usage: vqm render MODEL OUT.png [--animation NAME|INDEX|rest] [--time SECONDS] [--loop]
                 [--instances K] [--time-step DT] [--size WxH] [--view EX,EY,EZ,TX,TY,TZ]
                 [--fov DEG] [--frames F] [--device D]

Renders a glTF model (.gltf or .glb), skinned at an animation time, into an RGBA PNG: K
instances on a square grid in the x-z plane, instance i posed at SECONDS + i * DT, drawn with
diffuse shading and a depth buffer on a Vulkan device (a device is required). Background
pixels have alpha 0 and drawn pixels alpha 255. OUT.png is written through a temporary file
renamed into place when complete.

The camera is a right-handed look-at (up +Y) with a perspective projection, image row 0 at the
top; without --view it frames the bounding box of what is drawn (in the first frame).

Options:
)";

constexpr std::string_view kRenderOutro = R"(
With --frames F, the F frames' times advance by 1/30 s a frame and end at SECONDS (frame f of
0 .. F-1 at SECONDS - (F - 1 - f) / 30), and one line on standard error reports them:
  vqm render: F frames, K instances, WxH on DEVICE: R frames/s; record H us/frame (host),
  device D us/frame
(one line; R counts the whole frame: sampling locals, record, submit, wait, read back; H
is the host time to record a frame's command buffer; D the device time per frame, or "n/a"
when the queue has no timestamps).

Exit status: 0 success; 1 an unreadable or invalid model, no Vulkan device, a render or write
error (one line says why; no OUT.png is left); 2 bad usage.
)";

// The command's options: the shared glTF ones and the camera's, as raw text until the
// renderer's parsers (vqm/render/options.hpp) read them.
struct RenderOptions {
    GltfOptions gltf;
    std::string size, view, fov;  // empty: not given
    std::uint32_t frames = 1;
    bool framesGiven = false;
    bool help = false;
};

// A shared glTF row's setter on the command's GltfOptions.
template <Status (*Set)(GltfOptions&, std::string_view)>
Status onGltf(RenderOptions& o, std::string_view v) {
    return Set(o.gltf, v);
}

Status setRenderDevice(RenderOptions& o, std::string_view v) {
    if (auto s = setGltfDevice(o.gltf, v); !s) return s;
    if (o.gltf.device.by == DeviceChoice::By::cpu)
        return usage(
            "--device cpu: vqm render needs a Vulkan device (auto, gpu, an index or a "
            "name; see vqm devices)");
    return {};
}

// Keeps the text of a camera option (read once the parse is over).
template <std::string RenderOptions::*Field>
Status setText(RenderOptions& o, std::string_view v) {
    o.*Field = std::string(v);
    return {};
}

Status setFrames(RenderOptions& o, std::string_view v) {
    o.framesGiven = true;
    return setCount(
        o.frames, "--frames", v, [](std::uint64_t k) { return k != 0 && k <= 1000000; },
        "--frames: from 1 to 1000000");
}

// vqm render's options; --help lists them at column 26.
constexpr OptionRow<RenderOptions> kRenderOptions[] = {
    {gltfRow("--animation", "NAME|INDEX", "0",
             "the clip, by name or index (default: the first; 'rest': the rest pose)"),
     onGltf<setGltfAnimation>},
    {gltfRow("--time", "SECONDS", "0",
             "the time to sample (default 0), clamped to the clip unless --loop"),
     onGltf<setGltfTime>},
    {gltfRow("--loop", "", "", "wrap times into the clip instead of clamping them"),
     onGltf<setFlag<GltfOptions, &GltfOptions::loop>>},
    {gltfRow("--instances", "K", "1", "draw K instances (at least 1) on a square grid (default 1)"),
     onGltf<setGltfInstances>},
    {gltfRow("--time-step", "DT", "0", "instance i is sampled at SECONDS + i * DT (default 0)"),
     onGltf<setGltfTimeStep>},
    {gltfRow("--size", "WxH", "512x512",
             "the image's width and height in pixels (default 512x512)"),
     setText<&RenderOptions::size>},
    {gltfRow("--view", "EX,EY,EZ,TX,TY,TZ", "",
             "the eye and the target in scene space (default: frame what is drawn)")
         .withContinuation(26),
     setText<&RenderOptions::view>},
    {gltfRow("--fov", "DEG", "40", "the vertical field of view in degrees (default 40)"),
     setText<&RenderOptions::fov>},
    {gltfRow("--frames", "F", "1",
             "render F frames, write the last, report the speed on standard error"),
     setFrames},
    {deviceOptionSpec("the Vulkan device that renders: auto (the best one), gpu, an index\n"
                      "or a name (see vqm --help); cpu is refused"),
     setRenderDevice},
    {helpOptionSpec()},
};

bool endsWithPng(const std::string& s) {
    if (s.size() < 4) return false;
    std::string tail = s.substr(s.size() - 4);
    for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return tail == ".png";
}

Result<RenderOptions> parseRenderOptions(std::span<const std::string_view> args) {
    RenderOptions o;
    CommandSyntax syntax;
    syntax.command = "render";
    syntax.unknownOption = "unknown option '%s' (see vqm render --help)";
    auto parsed = parseOptions(syntax, kRenderOptions, args, o);
    if (!parsed) return parsed.error();
    if (parsed->help) {
        o.help = true;
        return o;
    }
    if (parsed->positional.size() != 2) return usage("vqm render needs MODEL and OUT.png");
    o.gltf.model = std::string(parsed->positional[0]);
    o.gltf.out = std::string(parsed->positional[1]);
    if (!endsWithPng(o.gltf.out))
        return usage("OUT must end in .png: '" + printable(o.gltf.out) + "'");
    if (o.gltf.instances == 0) o.gltf.instances = 1;
    return o;
}

#if VQM_CLI_RENDER

// The camera options' text through the renderer's parsers (each message names its option).
Result<render::CameraOptions> cameraOptions(const RenderOptions& o) {
    render::CameraOptions camera;
    if (!o.size.empty()) {
        auto size = render::parseSize(o.size);
        if (!size) return usage(size.error().message);
        camera.size = *size;
    }
    if (!o.view.empty()) {
        auto view = render::parseView(o.view);
        if (!view) return usage(view.error().message);
        camera.view = *view;
    }
    if (!o.fov.empty()) {
        auto fov = render::parseFov(o.fov);
        if (!fov) return usage(fov.error().message);
        camera.fovDegrees = *fov;
    }
    if (auto s = camera.validate(); !s) return usage(s.error().message);
    return camera;
}

// vqm's pose + skin recorded into the renderer's frames, as an engine does: a gpu::Context
// adopted from the renderer's instance, device and queue; each drawable skinned primitive
// (render::skinCrowdOnCpu's order) uploaded once with its skin's skeleton; per frame the locals of
// every instance sampled on the host and recorded into the renderer's vertex buffers by the
// frame's RecordHook.
//
// The grid: the CPU path adds gridOffset(i) to instance i's skinned vertices. Here it is added to
// the translation of every root node's sampled local (parents[n] == -1), so that every node's
// model transform, and so every joint global, is the grid translation after the pose: every
// node descends from some root. Skinning then gives offset + sum_j w_j (G_j B_j v) with the
// weights divided by their sum (SkinnedMesh), the CPU path's vertex; normals are unchanged by a
// translation. The spacing and the framing bounds come from the CPU skin of the first frame only.
//
// The one case kept on the CPU: several drawable primitives with more than one instance.
// gpu::SkinTargets places instance i of a primitive at offset + i x that primitive's vertex
// count, while the renderer interleaves all primitives per instance (stride = their sum).
struct DevicePrimitive {
    gpu::SkinnedMesh mesh;
    gpu::SkinSkeleton skeleton;
    gpu::SkinRecorder recorder;
    VkDeviceSize offset = 0;  // bytes: the primitive's first vertex in instance 0
};

struct DeviceSkin {
    gpu::Context context;
    std::vector<DevicePrimitive> primitives;
    std::vector<std::int32_t> parents;
    std::vector<gltf::PoseRequest> requests;
    std::vector<VQM> locals;  // instances x nodes, the current frame's
};

Result<DevicePrimitive> uploadPrimitive(gpu::Context& ctx, const gltf::Model& model,
                                        const gltf::SkinnedPrimitive& p,
                                        const std::vector<std::int32_t>& parents,
                                        std::size_t base) {
    const gltf::Skin& skin = model.skins[std::size_t(p.skin)];
    auto mesh = gpu::SkinnedMesh::create(ctx, p.view(), skin.inverseBindMatricesFloat);
    if (!mesh) return mesh.error();
    const std::vector<std::uint32_t> jointNodes(skin.joints.begin(), skin.joints.end());
    auto skeleton = gpu::SkinSkeleton::create(ctx, parents, jointNodes);
    if (!skeleton) return skeleton.error();
    auto recorder = gpu::SkinRecorder::create(ctx, {1, 1});  // renderFrame waits for each frame
    if (!recorder) return recorder.error();
    return DevicePrimitive{std::move(*mesh), std::move(*skeleton), std::move(*recorder),
                           12 * VkDeviceSize(base)};
}

// The device path for `model`, or nullptr where it cannot serve (see above).
Result<std::unique_ptr<DeviceSkin>> makeDeviceSkin(render::Renderer& renderer,
                                                   const gltf::Model& model,
                                                   std::uint32_t instances) {
    std::size_t drawable = 0;
    for (const auto& p : model.primitives) drawable += !p.indices.empty();
    if (drawable > 1 && instances > 1) return std::unique_ptr<DeviceSkin>();
    gpu::AdoptedDevice adopted{
        renderer.instance(), renderer.apiVersion(),         renderer.physicalDevice(),
        renderer.device(),   renderer.queueFamily(),        renderer.queue(),
        VK_NULL_HANDLE,      renderer.getInstanceProcAddr()};
    auto ctx = gpu::Context::adopt(adopted);
    if (!ctx) return ctx.error();
    auto skin =
        std::make_unique<DeviceSkin>(DeviceSkin{std::move(*ctx), {}, model.parents(), {}, {}});
    std::size_t base = 0;
    for (const auto& p : model.primitives) {
        if (p.indices.empty()) continue;
        auto prim = uploadPrimitive(skin->context, model, p, skin->parents, base);
        if (!prim) return prim.error();
        skin->primitives.push_back(std::move(*prim));
        base += p.vertexCount;
    }
    skin->requests.resize(instances);
    skin->locals.resize(std::size_t(instances) * model.nodes.size());
    return skin;
}

// Samples every instance's locals at its time, moves its roots to its grid cell, and writes
// them into each primitive's ring slot of `frame` (SkinRecorder::mapLocals), as an engine's
// sampler does, so that recording copies nothing.
Status sampleCrowd(DeviceSkin& d, const gltf::Model& model, const render::CrowdOptions& crowd,
                   double spacing, std::uint64_t frame) {
    for (std::uint32_t i = 0; i < crowd.instances; ++i)
        d.requests[i] = {crowd.animation, crowd.time + i * crowd.timeStep};
    if (auto s = gltf::sampleLocals(model, d.requests, crowd.mode, d.locals); !s) return s;
    const std::size_t nodes = model.nodes.size();
    for (std::uint32_t i = 0; i < crowd.instances; ++i) {
        const glm::vec3 offset(render::gridOffset(i, crowd.instances, spacing));
        for (std::size_t n = 0; n < nodes; ++n)
            if (d.parents[n] < 0) {
                VQM& root = d.locals[i * nodes + n];  // sampled: finite, q unit
                root = VQM(VQM::Unchecked{}, root.v() + offset, root.q(), root.M());
            }
    }
    for (DevicePrimitive& p : d.primitives) {
        auto ring = p.recorder.mapLocals(frame, p.skeleton, crowd.instances);
        if (!ring) return ring.error();
        for (std::size_t e = 0; e < ring->size(); ++e) (*ring)[e] = gpu::pack(d.locals[e]);
    }
    return {};
}

// The hook that records this frame's pose + skin of every primitive into the vertex buffers.
render::RecordHook recordHook(DeviceSkin& d, const render::Renderer& renderer,
                              std::uint32_t instances, std::uint64_t frame) {
    return
        [&d, buffers = renderer.vertexBuffers(), instances, frame](VkCommandBuffer cb) -> Status {
            for (DevicePrimitive& p : d.primitives) {
                const gpu::SkinTargets targets{
                    {buffers.positions, p.offset},
                    {p.mesh.hasNormals() ? buffers.normals : VK_NULL_HANDLE, p.offset},
                    {}};
                if (auto s = p.recorder.recordMappedPoseAndSkin(cb, frame, p.mesh, p.skeleton,
                                                                instances, targets);
                    !s)
                    return s;
            }
            return {};
        };
}

// The skinning of a run: the first frame's CPU skin (mesh, spacing, framing bounds), then the
// device path, or the CPU path for every frame where the device path cannot serve.
class FrameSkinner {
  public:
    Result<render::Bounds> skin(render::Renderer& renderer, const gltf::Model& model,
                                const render::CrowdOptions& crowd, std::uint64_t frame,
                                render::RecordHook& hook) {
        hook = [](VkCommandBuffer) -> Status { return {}; };
        if (frame == 0 || !device_) {
            auto c = render::skinCrowdOnCpu(model, crowd);
            if (!c) return c.error();
            if (frame == 0) {
                if (auto s = renderer.setMesh(c->vertexCount, c->instances, c->indices); !s)
                    return s.error();
                auto d = makeDeviceSkin(renderer, model, crowd.instances);
                if (!d) return d.error();
                device_ = std::move(*d);
                spacing_ = c->spacing;
                bounds_ = render::boundsOf(c->positions);
            }
            if (!device_) {
                if (auto s = renderer.uploadVertices(c->positions, c->normals); !s)
                    return s.error();
                return render::boundsOf(c->positions);
            }
        }
        if (auto s = sampleCrowd(*device_, model, crowd, spacing_, frame); !s) return s.error();
        hook = recordHook(*device_, renderer, crowd.instances, frame);
        return bounds_;
    }

  private:
    std::unique_ptr<DeviceSkin> device_;
    double spacing_ = 1.0;
    render::Bounds bounds_;
};

struct FrameTotals {
    double recordUs = 0, deviceUs = 0, seconds = 0;
    bool timed = true;
};

// Renders options.frames frames ending at --time; the last one's image.
Result<render::Image> renderFrames(render::Renderer& renderer, const GltfCommandStart& start,
                                   const RenderOptions& o, const render::CameraOptions& camera,
                                   FrameTotals& totals) {
    render::CrowdOptions crowd{start.animation, 0.0, start.options.timeStep, start.mode,
                               static_cast<std::uint32_t>(start.options.instances)};
    render::Image image;
    FrameSkinner skinner;  // destroyed before the renderer: it holds the adopted context
    const auto t0 = std::chrono::steady_clock::now();
    for (std::uint32_t f = 0; f < o.frames; ++f) {
        crowd.time = start.options.time - static_cast<double>(o.frames - 1 - f) / 30.0;
        render::RecordHook hook;
        auto bounds = skinner.skin(renderer, start.model, crowd, f, hook);
        if (!bounds) return bounds.error();
        auto cam = render::makeCamera(camera, *bounds);
        if (!cam) return cam.error();
        auto frame = renderer.renderFrame(*cam, hook);
        if (!frame) return frame.error();
        image = std::move(*frame);
        const render::FrameTimes t = renderer.lastFrameTimes();
        totals.recordUs += std::chrono::duration<double, std::micro>(t.record).count();
        totals.deviceUs += std::chrono::duration<double, std::micro>(t.device).count();
        totals.timed = totals.timed && t.device.count() >= 0;
    }
    totals.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return image;
}

// The --frames line (the format --help documents).
std::string framesReport(const RenderOptions& o, const render::Image& image,
                         const std::string& device, const FrameTotals& t) {
    const double n = o.frames;
    char deviceTime[64] = "n/a";
    if (t.timed) std::snprintf(deviceTime, sizeof deviceTime, "%.1f us/frame", t.deviceUs / n);
    char line[512];
    std::snprintf(line, sizeof line,
                  "vqm render: %u frames, %zu instances, %ux%u on %s: %.2f frames/s; record "
                  "%.1f us/frame (host), device %s",
                  o.frames, o.gltf.instances, image.width, image.height, device.c_str(),
                  t.seconds > 0 ? n / t.seconds : 0.0, t.recordUs / n, deviceTime);
    return line;
}

// The renderer's --device: auto is the renderer's own best device; the others the plan's index.
std::string rendererDevice(const GltfCommandStart& start) {
    return start.options.device.by == DeviceChoice::By::automatic
               ? std::string("auto")
               : std::to_string(start.plan.index);
}

// Everything after the start: open, render, check validation, write. One error line on failure.
Status renderToFile(const GltfCommandStart& start, const RenderOptions& o,
                    const render::CameraOptions& camera, const StreamFds& fds) {
    auto messages = std::make_shared<std::atomic<unsigned>>(0);
    render::RendererOptions ro;
    ro.device = rendererDevice(start);
    ro.validation = validationRequested();
    ro.synchronizationValidation = ro.validation;
    ro.onValidationMessage = [messages, err = fds.err](const gpu::ValidationMessage& m) {
        ++*messages;
        reportError(err, "vulkan validation: " + m.text);
    };
    FrameTotals totals;
    std::string device;
    Result<render::Image> image = makeError(Errc::device, "no frame");
    {
        auto renderer = render::Renderer::create(ro);
        if (!renderer) return renderer.error();
        device = renderer->deviceName();
        image = renderFrames(*renderer, start, o, camera, totals);
    }  // the renderer is gone: its messages while it is destroyed count too
    if (!image) return makeError(image.error().code, o.gltf.model + ": " + image.error().message);
    if (messages->load() != 0)
        return makeError(Errc::device, "the Vulkan validation layer reported " +
                                           std::to_string(messages->load()) + " message(s)");
    if (auto s = writeFileAtomically(
            o.gltf.out,
            [&](int, const std::string& path) { return render::writePng(path, *image); });
        !s)
        return s;
    if (o.framesGiven) (void)writeAll(fds.err, framesReport(o, *image, device, totals) + "\n");
    return {};
}

#endif

}  // namespace

ExitCode renderCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    ExitCode code = ExitCode::success;
    auto options = startCommand(parseRenderOptions(args), renderHelp(), fds, code);
    if (!options) return code;
#if VQM_CLI_RENDER
    auto camera = cameraOptions(*options);
    if (!camera) {
        reportError(fds.err, camera.error().message);
        return ExitCode::usage;
    }
    auto start = startGltfCommand(options->gltf, fds, code);
    if (!start) return code;
    for (const std::string& w : start->model.warnings) reportError(fds.err, "warning: " + w);
    if (auto s = renderToFile(*start, *options, *camera, fds); !s) {
        reportError(fds.err, s.error().message);
        return ExitCode::failure;
    }
    return ExitCode::success;
#else
    reportError(fds.err, "this vqm was built without the renderer (VQM_BUILD_RENDER=OFF)");
    return ExitCode::failure;
#endif
}

std::string_view renderHelp() {
    static const std::string text =
        std::string(kRenderIntro) + formatOptions(kRenderOptions, 26) + std::string(kRenderOutro);
    return text;
}

}  // namespace vqm::cli
