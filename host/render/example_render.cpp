// The renderer as an engine uses it: K instances of a glTF model, skinned on the CPU by vqm's
// reference (the device path records vqm's pose + skin into the same vertex buffers), drawn into
// one PNG. Usage: vqm_example_render MODEL OUT.png [the options of vqm/render/options.hpp]
// Prints one line with the device and the frame times; errors are one line, exit 1 (2 for a
// bad usage). VQM_VALIDATION=1 (as for the vqm tool) runs under the Khronos validation layer and
// exits 1 after any message.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <vector>

#include "vqm/gltf/model.hpp"
#include "vqm/render/crowd.hpp"
#include "vqm/render/options.hpp"
#include "vqm/render/renderer.hpp"

namespace {

std::atomic<int> validationMessages{0};

int fail(const vqm::Error& e, int code) {
    std::fprintf(stderr, "vqm_example_render: %s\n", e.message.c_str());
    return code;
}

// Renders args.frames frames (time advancing by 1/30 s a frame), writes the last one.
vqm::Status run(const vqm::render::RenderArguments& args) {
    using namespace vqm::render;
    auto model = vqm::gltf::load(args.model);
    if (!model) return model.error();
    auto animation = findAnimation(*model, args.animation);
    if (!animation) return animation.error();
    RendererOptions options;
    options.device = args.device;
    const char* validate = std::getenv("VQM_VALIDATION");
    options.validation = validate != nullptr && std::strcmp(validate, "1") == 0;
    options.synchronizationValidation = options.validation;
    options.onValidationMessage = [](const vqm::gpu::ValidationMessage& m) {
        ++validationMessages;
        std::fprintf(stderr, "vqm_example_render: validation: %s\n", m.text.c_str());
    };
    auto renderer = Renderer::create(options);
    if (!renderer) return renderer.error();
    CrowdOptions crowd{*animation, args.time, args.timeStep,
                       args.loop ? vqm::gltf::TimeMode::loop : vqm::gltf::TimeMode::clamp,
                       args.instances};
    Image image;
    double recordUs = 0, totalUs = 0, deviceUs = 0;
    for (std::uint32_t f = 0; f < args.frames; ++f) {
        crowd.time = args.time + f / 30.0;
        auto c = skinCrowdOnCpu(*model, crowd);
        if (!c) return c.error();
        if (f == 0)
            if (auto s = renderer->setMesh(c->vertexCount, c->instances, c->indices); !s) return s;
        if (auto s = renderer->uploadVertices(c->positions, c->normals); !s) return s;
        auto camera = makeCamera(args.camera, boundsOf(c->positions));
        if (!camera) return camera.error();
        auto frame = renderer->renderFrame(*camera);
        if (!frame) return frame.error();
        image = std::move(*frame);
        recordUs +=
            std::chrono::duration<double, std::micro>(renderer->lastFrameTimes().record).count();
        totalUs +=
            std::chrono::duration<double, std::micro>(renderer->lastFrameTimes().total).count();
        deviceUs +=
            std::chrono::duration<double, std::micro>(renderer->lastFrameTimes().device).count();
    }
    if (auto s = writePng(args.output, image); !s) return s;
    std::printf(
        "%s: %u instance(s), %ux%u, %u frame(s) on %s: %.1f frames/s (render only), "
        "record %.1f us, device %.1f us a frame\n",
        args.output.c_str(), args.instances, image.width, image.height, args.frames,
        renderer->deviceName().c_str(), 1e6 * args.frames / totalUs, recordUs / args.frames,
        deviceUs / args.frames);
    return {};
}

}  // namespace

int main(int argc, char** argv) {
    const std::vector<std::string_view> words(argv + 1, argv + argc);
    auto args = vqm::render::parseRenderArguments(words);
    if (!args) return fail(args.error(), 2);
    if (auto s = run(*args); !s) return fail(s.error(), 1);
    return validationMessages == 0 ? 0 : 1;
}
