// vqm_render: the camera maths against hand-computed values, the option parsers' refusals, the
// PNG writer read back with libpng, and the renderer on the Vulkan device (lavapipe in CI, the
// validation layer with synchronization validation on: any message fails a test; no device
// fails, never skips) against a silhouette rasterised here in double precision.
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gltf/model.hpp"
#include "vqm/render/camera.hpp"
#include "vqm/render/crowd.hpp"
#include "vqm/render/image.hpp"
#include "vqm/render/options.hpp"
#include "vqm/render/renderer.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_gpu_test_support.hpp"
#include "vqm_render_test_support.hpp"

namespace {

using namespace vqm;
using namespace vqm::render;
using vqm::test::compare;
using vqm::test::Compared;
using vqm::test::silhouette;

std::string dataPath(const char* name) {
    return std::string(VQM_SOURCE_DIR) + "/tests/data/" + name;
}

void expectNear(const glm::dvec4& got, const glm::dvec4& want, double tol = 1e-12) {
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(got[c], want[c], tol) << "component " << c;
}

// ---------------------------------------------------------------------------------------------
// The camera (pure functions).

TEST(render_camera, LookAtIsRightHandedWithUpY) {
    // Eye on +Z looking at the origin: the view is a translation by -5 along z.
    const Mat4<double> a = lookAt({0, 0, 5}, {0, 0, 0});
    expectNear(a * glm::dvec4(1, 2, 3, 1), {1, 2, -2, 1});
    // Eye on +X looking at the origin: forward -X, right = forward x up = (0, 0, -1), up +Y.
    const Mat4<double> b = lookAt({3, 0, 0}, {0, 0, 0});
    expectNear(b * glm::dvec4(0, 0, -1, 1), {1, 0, -3, 1});
    expectNear(b * glm::dvec4(0, 1, 0, 1), {0, 1, -3, 1});
    expectNear(b * glm::dvec4(0, 0, 0, 1), {0, 0, -3, 1});
}

TEST(render_camera, PerspectiveMapsToVulkanClipSpaceWithYDown) {
    // fov 90, aspect 2, near 1, far 3: f = 1, x scale f / aspect = 0.5, y scale -1 (y down),
    // depth far / (near - far) = -1.5 and -(far near) / (far - near) = -1.5, w = -z.
    const Mat4<double> p = perspective(90.0, 2.0, 1.0, 3.0);
    expectNear(p * glm::dvec4(1, 1, -1, 1), {0.5, -1, 0, 1});  // near plane: depth 0
    expectNear(p * glm::dvec4(0, 0, -3, 1), {0, 0, 3, 3});     // far plane: depth 1
    EXPECT_NEAR(p[0][0], 0.5, 1e-15);
    EXPECT_NEAR(p[1][1], -1.0, 1e-15);
    EXPECT_NEAR(p[2][2], -1.5, 1e-15);
    EXPECT_NEAR(p[3][2], -1.5, 1e-15);
    EXPECT_EQ(p[2][3], -1.0);
}

TEST(render_camera, ProjectPutsUpAtRowZeroAndRightAtTheLastColumn) {
    CameraOptions o;
    o.size = {200, 100};
    o.fovDegrees = 90.0;
    o.view = View{{0, 0, 2}, {0, 0, 0}};
    Bounds b;
    b.add({-1, -1, -1});
    b.add({1, 1, 1});
    auto c = makeCamera(o, b);
    ASSERT_TRUE(c);
    // The target is the image centre; at distance 2, tan 45 = 1: y = +2 is the top edge (row
    // 0), x = +2 * aspect the right edge.
    const Projected centre = project(*c, {0, 0, 0});
    EXPECT_NEAR(centre.x, 100.0, 1e-9);
    EXPECT_NEAR(centre.y, 50.0, 1e-9);
    EXPECT_NEAR(centre.w, 2.0, 1e-12);
    const Projected top = project(*c, {0, 2, 0});
    EXPECT_NEAR(top.y, 0.0, 1e-9);
    EXPECT_NEAR(top.x, 100.0, 1e-9);
    const Projected right = project(*c, {4, 0, 0});
    EXPECT_NEAR(right.x, 200.0, 1e-9);
    // Depth range from the bounding sphere (r = sqrt 3, s = 2).
    EXPECT_NEAR(c->far, 1.01 * (2 + std::sqrt(3.0)), 1e-12);
    EXPECT_NEAR(c->near, std::max(0.99 * (2 - std::sqrt(3.0)), 1e-4 * c->far), 1e-12);
    EXPECT_LT(project(*c, {0, 0, 1}).depth, project(*c, {0, 0, -1}).depth);
    EXPECT_LE(project(*c, {0, 0, -std::sqrt(3.0)}).depth, 1.0);
    // Behind the eye: w <= 0.
    EXPECT_LT(project(*c, {0, 0, 3}).w, 0.0);
}

TEST(render_camera, FramingPutsTheEyeOnPlusZAtTheSphereDistance) {
    Bounds b;
    b.add({-1, -1, -1});
    b.add({1, 1, 1});
    CameraOptions o;
    o.fovDegrees = 60.0;
    o.size = {300, 150};  // wide: the vertical half angle 30 degrees is the tighter one
    auto wide = makeCamera(o, b);
    ASSERT_TRUE(wide);
    // r = sqrt 3, d = r / sin 30 = 2 sqrt 3.
    EXPECT_NEAR(wide->eye.x, 0.0, 1e-15);
    EXPECT_NEAR(wide->eye.y, 0.0, 1e-15);
    EXPECT_NEAR(wide->eye.z, 2 * std::sqrt(3.0), 1e-12);
    EXPECT_EQ(wide->target, Vec3<double>(0.0));
    // Tall (100 x 200): the horizontal half angle atan(tan 30 / 2) has sine 1 / sqrt 13, so
    // d = sqrt 3 sqrt 13 = sqrt 39.
    o.size = {100, 200};
    auto tall = makeCamera(o, b);
    ASSERT_TRUE(tall);
    EXPECT_NEAR(tall->eye.z, std::sqrt(39.0), 1e-12);
    // Every box corner lands inside the image, and the box is offset with its centre.
    Bounds shifted;
    shifted.add({9, 19, 29});
    shifted.add({11, 21, 31});
    auto s = makeCamera(o, shifted);
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->eye.x, 10.0, 1e-12);
    EXPECT_NEAR(s->eye.y, 20.0, 1e-12);
    EXPECT_NEAR(s->eye.z, 30.0 + std::sqrt(39.0), 1e-12);
    for (int k = 0; k < 8; ++k) {
        const Vec3<double> corner(k & 1 ? 11 : 9, k & 2 ? 21 : 19, k & 4 ? 31 : 29);
        const Projected p = project(*s, corner);
        EXPECT_GT(p.x, 0.0);
        EXPECT_LT(p.x, 100.0);
        EXPECT_GT(p.y, 0.0);
        EXPECT_LT(p.y, 200.0);
        EXPECT_GT(p.depth, 0.0);
        EXPECT_LT(p.depth, 1.0);
    }
}

TEST(render_camera, ValidateRefusesBadSizesFovsAndViews) {
    auto refused = [](const CameraOptions& o, const char* option) {
        const Status s = o.validate();
        ASSERT_FALSE(s);
        EXPECT_EQ(s.error().code, Errc::invalid_argument);
        EXPECT_NE(s.error().message.find(option), std::string::npos) << s.error().message;
    };
    EXPECT_TRUE(CameraOptions{}.validate());
    for (ImageSize bad : {ImageSize{0, 10}, ImageSize{10, 0}, ImageSize{kMaxImageSide + 1, 10}}) {
        CameraOptions o;
        o.size = bad;
        refused(o, "--size");
    }
    for (double fov : {0.0, -5.0, 180.0, 200.0, std::nan(""), double(INFINITY)}) {
        CameraOptions o;
        o.fovDegrees = fov;
        refused(o, "--fov");
    }
    for (View v : {View{{1, 2, 3}, {1, 2, 3}}, View{{0, 5, 0}, {0, 0, 0}},
                   View{{0, 0, std::nan("")}, {0, 0, 0}}, View{{0, 0, 1}, {INFINITY, 0, 0}}}) {
        CameraOptions o;
        o.view = v;
        refused(o, "--view");
    }
    CameraOptions o;
    o.fovDegrees = 0.0;
    EXPECT_FALSE(makeCamera(o, Bounds{}));
}

// ---------------------------------------------------------------------------------------------
// The option parsers.

TEST(render_options, ParsersReadGoodValues) {
    auto size = parseSize("640x480");
    ASSERT_TRUE(size);
    EXPECT_EQ(size->width, 640u);
    EXPECT_EQ(size->height, 480u);
    auto view = parseView("1,2.5,-3,0,0,1e-1");
    ASSERT_TRUE(view);
    EXPECT_EQ(view->eye, Vec3<double>(1, 2.5, -3));
    EXPECT_EQ(view->target, Vec3<double>(0, 0, 0.1));
    auto fov = parseFov("35.5");
    ASSERT_TRUE(fov);
    EXPECT_EQ(*fov, 35.5);
}

TEST(render_options, ParsersRefuseBadValuesNamingTheOption) {
    for (const char* bad : {"512", "0x5", "5x0", "axb", "10x10x", "x10", "-5x5", "20000x10", ""}) {
        auto r = parseSize(bad);
        ASSERT_FALSE(r) << bad;
        EXPECT_EQ(r.error().code, Errc::invalid_argument);
        EXPECT_EQ(r.error().message.rfind("--size", 0), 0u) << r.error().message;
    }
    for (const char* bad : {"1,2,3,4,5", "1,2,3,4,5,6,7", "1,2,3,1,2,3", "0,4,0,0,0,0",
                            "1,2,3,4,5,nan", "1,2,3,4,5,inf", "1,,3,4,5,6", "a,b,c,d,e,f", ""}) {
        auto r = parseView(bad);
        ASSERT_FALSE(r) << bad;
        EXPECT_EQ(r.error().message.rfind("--view", 0), 0u) << r.error().message;
    }
    for (const char* bad : {"abc", "0", "-10", "180", "1e3", "nan", "40deg", ""}) {
        auto r = parseFov(bad);
        ASSERT_FALSE(r) << bad;
        EXPECT_EQ(r.error().message.rfind("--fov", 0), 0u) << r.error().message;
    }
}

TEST(render_options, ArgumentsUseTheIssuesOptionNames) {
    const std::vector<std::string_view> words = {
        "m.glb", "--animation", "Walk",     "--time", "1.5",      "--loop",   "--instances",
        "16",    "--time-step", "0.25",     "--size", "320x200",  "--view",   "1,2,3,0,0,0",
        "--fov", "30",          "--frames", "4",      "--device", "llvmpipe", "out.png"};
    auto a = parseRenderArguments(words);
    ASSERT_TRUE(a) << a.error().message;
    EXPECT_EQ(a->model, "m.glb");
    EXPECT_EQ(a->output, "out.png");
    EXPECT_EQ(a->animation, "Walk");
    EXPECT_EQ(a->time, 1.5);
    EXPECT_TRUE(a->loop);
    EXPECT_EQ(a->instances, 16u);
    EXPECT_EQ(a->timeStep, 0.25);
    EXPECT_EQ(a->camera.size.width, 320u);
    EXPECT_EQ(a->camera.size.height, 200u);
    ASSERT_TRUE(a->camera.view);
    EXPECT_EQ(a->camera.view->eye, Vec3<double>(1, 2, 3));
    EXPECT_EQ(a->camera.fovDegrees, 30.0);
    EXPECT_EQ(a->frames, 4u);
    EXPECT_EQ(a->device, "llvmpipe");
    // Defaults: 512x512, fov 40, framed.
    const std::vector<std::string_view> two = {"m.glb", "o.png"};
    auto d = parseRenderArguments(two);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->camera.size.width, 512u);
    EXPECT_EQ(d->camera.size.height, 512u);
    EXPECT_EQ(d->camera.fovDegrees, 40.0);
    EXPECT_FALSE(d->camera.view);
    EXPECT_EQ(d->instances, 1u);
    EXPECT_EQ(d->frames, 1u);
    for (std::vector<std::string_view> bad : {std::vector<std::string_view>{"m.glb"},
                                              {"m.glb", "o.png", "x"},
                                              {"m.glb", "o.png", "--size"},
                                              {"m.glb", "o.png", "--fov", "0"},
                                              {"m.glb", "o.png", "--instances", "0"},
                                              {"m.glb", "o.png", "--frames", "-1"},
                                              {"m.glb", "o.png", "--zoom", "2"},
                                              {"m.glb", "o.png", "--fov", "30", "--fov", "30"}})
        EXPECT_FALSE(parseRenderArguments(bad));
}

// ---------------------------------------------------------------------------------------------
// The crowd (CPU skinning, grid layout).

TEST(render_crowd, GridIsSquareCentredAndInTheXzPlane) {
    // 16 instances: a 4 x 4 grid, columns and rows at -1.5, -0.5, 0.5, 1.5 spacings.
    EXPECT_EQ(gridOffset(0, 16, 2.0), Vec3<double>(-3, 0, -3));
    EXPECT_EQ(gridOffset(1, 16, 2.0), Vec3<double>(-1, 0, -3));
    EXPECT_EQ(gridOffset(4, 16, 2.0), Vec3<double>(-3, 0, -1));
    EXPECT_EQ(gridOffset(15, 16, 2.0), Vec3<double>(3, 0, 3));
    // 5 instances: ceil(sqrt 5) = 3 columns; instance 4 is the centre.
    EXPECT_EQ(gridOffset(4, 5, 1.0), Vec3<double>(0, 0, 0));
    EXPECT_EQ(gridOffset(3, 5, 1.0), Vec3<double>(-1, 0, 0));
    EXPECT_EQ(gridOffset(0, 1, 7.0), Vec3<double>(0, 0, 0));
}

TEST(render_crowd, AnimationsByNameOrIndex) {
    auto fox = gltf::load(dataPath("Fox.glb"));
    ASSERT_TRUE(fox);
    EXPECT_EQ(*findAnimation(*fox, "Walk"), 1);
    EXPECT_EQ(*findAnimation(*fox, "2"), 2);
    EXPECT_EQ(*findAnimation(*fox, ""), 0);
    for (const char* bad : {"walk", "3", "-1", "1x"}) {
        auto r = findAnimation(*fox, bad);
        ASSERT_FALSE(r) << bad;
        EXPECT_EQ(r.error().message.rfind("--animation", 0), 0u);
    }
}

TEST(render_crowd, InstanceIIsTheModelAtItsTimeMovedToItsGridCell) {
    auto model = gltf::load(dataPath("CesiumMan.glb"));
    ASSERT_TRUE(model);
    CrowdOptions o;
    o.animation = 0;
    o.time = 0.2;
    o.timeStep = 0.3;
    o.instances = 4;
    auto crowd = skinCrowdOnCpu(*model, o);
    ASSERT_TRUE(crowd) << crowd.error().message;
    ASSERT_EQ(crowd->positions.size(), 4 * crowd->vertexCount);
    EXPECT_GT(crowd->spacing, 0.0);
    for (std::uint32_t i = 0; i < 4; ++i) {
        CrowdOptions one = o;
        one.instances = 1;
        one.time = o.time + i * o.timeStep;
        auto single = skinCrowdOnCpu(*model, one);
        ASSERT_TRUE(single);
        const glm::vec3 offset(gridOffset(i, 4, crowd->spacing));
        double worst = 0;
        for (std::size_t v = 0; v < crowd->vertexCount; ++v) {
            const std::size_t k = i * crowd->vertexCount + v;
            worst = std::max(
                worst, double(glm::length(crowd->positions[k] - offset - single->positions[v])));
            worst = std::max(worst, double(glm::length(crowd->normals[k] - single->normals[v])));
        }
        EXPECT_LT(worst, 1e-5) << "instance " << i;
    }
    // The poses differ from instance to instance (the clip moves).
    double moved = 0;
    const glm::vec3 d(gridOffset(1, 4, crowd->spacing) - gridOffset(0, 4, crowd->spacing));
    for (std::size_t v = 0; v < crowd->vertexCount; ++v)
        moved = std::max(moved, double(glm::length(crowd->positions[crowd->vertexCount + v] - d -
                                                   crowd->positions[v])));
    EXPECT_GT(moved, 0.01);
    o.instances = 0;
    EXPECT_FALSE(skinCrowdOnCpu(*model, o));
}

// ---------------------------------------------------------------------------------------------
// PNG.

Image testImage(std::uint32_t w, std::uint32_t h) {
    Image img{w, h, std::vector<std::uint8_t>(4 * std::size_t(w) * h)};
    for (std::size_t k = 0; k < img.rgba.size(); ++k)
        img.rgba[k] = std::uint8_t((k * 37 + k / 7) & 0xff);
    return img;
}

TEST(render_png, WrittenFileIsAnRgbaPngEqualToTheImage) {
    const Image img = testImage(37, 11);
    const std::string path = test::tempPath("image.png");
    ASSERT_TRUE(writePng(path, img));
    // The header as the PNG specification lays it out: signature, IHDR with width, height,
    // bit depth 8, colour type 6 (RGBA), no interlace.
    const std::string bytes = test::readBytes(path);
    ASSERT_GT(bytes.size(), 33u);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    EXPECT_EQ(bytes.substr(12, 4), "IHDR");
    auto be32 = [&](std::size_t at) {
        return (std::uint32_t(std::uint8_t(bytes[at])) << 24) |
               (std::uint32_t(std::uint8_t(bytes[at + 1])) << 16) |
               (std::uint32_t(std::uint8_t(bytes[at + 2])) << 8) |
               std::uint32_t(std::uint8_t(bytes[at + 3]));
    };
    EXPECT_EQ(be32(16), 37u);
    EXPECT_EQ(be32(20), 11u);
    EXPECT_EQ(int(bytes[24]), 8);
    EXPECT_EQ(int(bytes[25]), 6);
    EXPECT_EQ(int(bytes[28]), 0);
    auto back = readPng(path);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->width, img.width);
    EXPECT_EQ(back->height, img.height);
    EXPECT_TRUE(back->rgba == img.rgba);
}

TEST(render_png, BadImagesAndFilesAreErrors) {
    Image bad = testImage(4, 4);
    bad.rgba.pop_back();
    EXPECT_EQ(writePng(test::tempPath("bad.png"), bad).error().code, Errc::invalid_argument);
    EXPECT_EQ(writePng("/nonexistent-dir/x.png", testImage(2, 2)).error().code, Errc::io);
    const std::string notPng = test::tempPath("not.png");
    test::writeBytes(notPng, "this is no PNG");
    EXPECT_EQ(readPng(notPng).error().code, Errc::parse);
    EXPECT_EQ(readPng("/nonexistent-dir/x.png").error().code, Errc::io);
}

// ---------------------------------------------------------------------------------------------
// The renderer on the device.

class render_gpu : public ::testing::Test {
  protected:
    Renderer& open() {
        RendererOptions o;
        o.validation = true;
        o.synchronizationValidation = true;
        o.onValidationMessage = [log = log_](const gpu::ValidationMessage& m) { log->add(m); };
        auto r = Renderer::create(o);
        if (!r) {
            ADD_FAILURE() << "no renderer (these tests need a Vulkan device, e.g. Mesa lavapipe "
                             "from mesa-vulkan-drivers): "
                          << r.error().message;
            throw std::runtime_error("no Vulkan renderer");
        }
        renderer_.emplace(std::move(*r));
        return *renderer_;
    }
    void TearDown() override {
        renderer_.reset();
        for (const auto& m : log_->take()) ADD_FAILURE() << "validation message: " << m;
    }

    std::shared_ptr<test::gpu::ValidationLog> log_ = std::make_shared<test::gpu::ValidationLog>();
    std::optional<Renderer> renderer_;
};

// Renders one CPU-skinned instance of `file` at `time` and compares silhouettes.
void expectSilhouette(Renderer& r, const char* file, const char* animation, double time,
                      const CameraOptions& options) {
    SCOPED_TRACE(std::string(file) + " at " + std::to_string(time));
    auto model = gltf::load(dataPath(file));
    ASSERT_TRUE(model) << model.error().message;
    auto anim = findAnimation(*model, animation);
    ASSERT_TRUE(anim);
    CrowdOptions co;
    co.animation = *anim;
    co.time = time;
    auto crowd = skinCrowdOnCpu(*model, co);
    ASSERT_TRUE(crowd) << crowd.error().message;
    ASSERT_TRUE(r.setMesh(crowd->vertexCount, crowd->instances, crowd->indices));
    ASSERT_TRUE(r.uploadVertices(crowd->positions, crowd->normals));
    auto camera = makeCamera(options, boundsOf(crowd->positions));
    ASSERT_TRUE(camera);
    auto image = r.renderFrame(*camera);
    ASSERT_TRUE(image) << image.error().message;
    ASSERT_EQ(image->width, options.size.width);
    ASSERT_EQ(image->height, options.size.height);
    const Compared c = compare(*image, silhouette(*crowd, *camera));
    const std::size_t pixels = std::size_t(image->width) * image->height;
    EXPECT_EQ(c.otherAlpha, 0u);
    EXPECT_GT(c.drawn, pixels / 50) << "the model covers too little of the image to compare";
    EXPECT_LT(c.drawn, pixels / 2) << "the background must show";
    EXPECT_LE(double(c.differing), 0.005 * double(pixels))
        << c.differing << " of " << pixels << " pixels differ (" << c.drawn << " drawn)";
}

TEST_F(render_gpu, CesiumManSilhouettesEqualTheCpuReferenceAtTwoTimes) {
    Renderer& r = open();
    CameraOptions framed;  // framed from +Z, non-square
    framed.size = {320, 240};
    expectSilhouette(r, "CesiumMan.glb", "", 0.3, framed);
    CameraOptions side;
    side.size = {256, 256};
    side.fovDegrees = 35.0;
    side.view = View{{2.5, 1.5, 1.0}, {0.0, 0.7, 0.0}};
    expectSilhouette(r, "CesiumMan.glb", "", 1.4, side);
}

TEST_F(render_gpu, FoxSilhouettesEqualTheCpuReferenceAtTwoTimes) {
    Renderer& r = open();
    CameraOptions framed;
    framed.size = {240, 320};
    expectSilhouette(r, "Fox.glb", "Walk", 0.5, framed);
    CameraOptions above;
    above.size = {256, 256};
    above.fovDegrees = 50.0;
    above.view = View{{-120.0, 150.0, 160.0}, {0.0, 30.0, 0.0}};
    expectSilhouette(r, "Fox.glb", "Run", 0.35, above);
}

TEST_F(render_gpu, FrameIsShadedRightSideUpAndTheHookRunsFirst) {
    Renderer& r = open();
    // One triangle with its apex up (+Y), its normal towards the camera.
    const std::vector<glm::vec3> pos = {{-1, -1, 0}, {1, -1, 0}, {0, 1, 0}};
    const std::vector<glm::vec3> nrm(3, glm::vec3(0, 0, 1));
    const std::vector<std::uint32_t> idx = {0, 1, 2};
    ASSERT_TRUE(r.setMesh(3, 1, idx));
    ASSERT_TRUE(r.uploadVertices(pos, nrm));
    CameraOptions o;
    o.size = {64, 64};
    o.view = View{{0, 0, 4}, {0, 0, 0}};
    auto camera = makeCamera(o, boundsOf(pos));
    ASSERT_TRUE(camera);
    int hookCalls = 0;
    auto image = r.renderFrame(*camera, [&](VkCommandBuffer cb) {
        EXPECT_NE(cb, VK_NULL_HANDLE);
        ++hookCalls;
        return Status{};
    });
    ASSERT_TRUE(image);
    EXPECT_EQ(hookCalls, 1);
    const FrameTimes times = r.lastFrameTimes();
    EXPECT_GE(times.total, times.record);
    EXPECT_NE(times.device.count(), 0);  // measured (> 0) or unknown (-1)
    // The apex is near the top: row 20 is narrower than row 40.
    auto width = [&](std::uint32_t j) {
        int n = 0;
        for (std::uint32_t i = 0; i < 64; ++i) n += image->alpha(i, j) == 255;
        return n;
    };
    EXPECT_GT(width(40), width(20));
    EXPECT_GT(width(20), 0);
    EXPECT_EQ(image->alpha(0, 0), 0);
    // Drawn pixels are lit (not black), the background is transparent black.
    const std::size_t centre = 4 * (32 * 64 + 32);
    EXPECT_GT(image->rgba[centre], 60);
    EXPECT_EQ(image->rgba[0], 0);
    // A failing hook ends the frame with its error.
    auto failed = r.renderFrame(*camera, [](VkCommandBuffer) -> Status {
        return makeError(Errc::unsupported, "hook says no");
    });
    ASSERT_FALSE(failed);
    EXPECT_EQ(failed.error().message, "hook says no");
    // And the renderer still works afterwards; the PNG holds the frame.
    auto again = r.renderFrame(*camera);
    ASSERT_TRUE(again);
    EXPECT_TRUE(again->rgba == image->rgba);
    const std::string path = test::tempPath("triangle.png");
    ASSERT_TRUE(writePng(path, *again));
    auto back = readPng(path);
    ASSERT_TRUE(back);
    EXPECT_TRUE(back->rgba == again->rgba);
}

TEST_F(render_gpu, ExposesItsObjectsAndRefusesBadMeshes) {
    Renderer& r = open();
    EXPECT_NE(r.instance(), VK_NULL_HANDLE);
    EXPECT_NE(r.physicalDevice(), VK_NULL_HANDLE);
    EXPECT_NE(r.device(), VK_NULL_HANDLE);
    EXPECT_NE(r.queue(), VK_NULL_HANDLE);
    ASSERT_NE(r.getInstanceProcAddr(), nullptr);
    EXPECT_NE(r.getInstanceProcAddr()(r.instance(), "vkCreateDevice"), nullptr);
    EXPECT_FALSE(r.deviceName().empty());
    // The family has graphics and compute.
    std::uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(r.physicalDevice(), &n, nullptr);
    std::vector<VkQueueFamilyProperties> families(n);
    vkGetPhysicalDeviceQueueFamilyProperties(r.physicalDevice(), &n, families.data());
    ASSERT_LT(r.queueFamily(), n);
    const VkQueueFlags gc = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
    EXPECT_EQ(families[r.queueFamily()].queueFlags & gc, gc);

    EXPECT_EQ(r.vertexBuffers().positions, VK_NULL_HANDLE);
    const std::vector<glm::vec3> three(3);
    EXPECT_EQ(r.uploadVertices(three, three).error().code, Errc::invalid_argument);
    EXPECT_EQ(r.renderFrame(Camera{}).error().code, Errc::invalid_argument);
    const std::vector<std::uint32_t> outOfRange = {0, 1, 3}, notTriangles = {0, 1};
    EXPECT_EQ(r.setMesh(3, 1, outOfRange).error().code, Errc::invalid_argument);
    EXPECT_EQ(r.setMesh(3, 1, notTriangles).error().code, Errc::invalid_argument);
    EXPECT_EQ(r.setMesh(0, 1, outOfRange).error().code, Errc::invalid_argument);
    EXPECT_EQ(r.setMesh(3, 0, outOfRange).error().code, Errc::invalid_argument);
    const std::vector<std::uint32_t> tri = {0, 1, 2};
    ASSERT_TRUE(r.setMesh(3, 2, tri));
    EXPECT_EQ(r.vertexBuffers().bytes, 72u);
    EXPECT_NE(r.vertexBuffers().normals, VK_NULL_HANDLE);
    EXPECT_EQ(r.uploadVertices(three, three).error().code, Errc::size_mismatch);
    Camera tooBig;
    tooBig.size = {0, 4};
    EXPECT_EQ(r.renderFrame(tooBig).error().code, Errc::invalid_argument);
}

TEST(render_device, NoMatchingDeviceIsAClearError) {
    RendererOptions o;
    o.device = "no such device name";
    auto r = Renderer::create(o);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::device);
    EXPECT_NE(r.error().message.find("no such device name"), std::string::npos)
        << r.error().message;
}

}  // namespace
