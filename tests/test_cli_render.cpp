// `vqm render` as users run it: the built vqm binary on the Vulkan device, under the validation
// layer (VQM_VALIDATION=1, so that any message is exit 1). The PNG is read back and checked (size,
// RGBA, alpha only 0 or 255, a drawn figure on a transparent background), --frames reports its
// summary line on standard error, and every bad input is one "vqm: ..." line with its exit code
// and leaves no file (neither OUT.png nor a temporary one) behind. Without a Vulkan device these
// cases fail; they never skip.
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gltf/model.hpp"
#include "vqm/render/camera.hpp"
#include "vqm/render/crowd.hpp"
#include "vqm/render/image.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_process_test_support.hpp"
#include "vqm_render_test_support.hpp"

#ifndef VQM_CLI_PATH
#error "VQM_CLI_PATH must name the vqm binary (tests/cli_render.cmake)"
#endif

namespace {

namespace fs = std::filesystem;

const std::string kModel = std::string(VQM_SOURCE_DIR) + "/tests/data/CesiumMan.glb";

struct RenderRun {
    int code = -1;
    std::string out, err;
};

// Each case in a directory of its own (under the process's tempDir, removed when it ends).
class cli_render : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::path(vqm::test::tempDir("vqm_cli_render")) /
               ::testing::UnitTest::GetInstance()->current_test_info()->name();
        ASSERT_TRUE(fs::create_directory(dir_)) << dir_;
    }

    // `vqm render ARGS` with VQM_VALIDATION=1; standard error kept apart from standard output.
    RenderRun render(const std::string& args) {
        const fs::path err = dir_ / "stderr.txt";
        const auto run = vqm::test::runCommand("{ VQM_VALIDATION=1 " + std::string(VQM_CLI_PATH) +
                                               " render " + args + " 2>'" + err.string() + "'; }");
        RenderRun r{run.code, run.out, vqm::test::readBytes(err)};
        fs::remove(err);
        return r;
    }

    // The names in the test's directory (what a run left behind).
    std::vector<std::string> leftovers() const {
        std::vector<std::string> names;
        for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
        return names;
    }

    fs::path dir_;
};

TEST_F(cli_render, OneInstanceIsAnOpaqueFigureOnATransparentBackground) {
    const fs::path out = dir_ / "one.png";
    const RenderRun r = render("'" + kModel + "' '" + out.string() + "' --size 128x96");
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(r.err, "");  // no summary without --frames, no validation message
    auto image = vqm::render::readPng(out);
    ASSERT_TRUE(image) << image.error().message;
    ASSERT_EQ(image->width, 128u);
    ASSERT_EQ(image->height, 96u);
    ASSERT_EQ(image->rgba.size(), 4u * 128 * 96);
    std::size_t drawn = 0;
    for (std::uint32_t j = 0; j < image->height; ++j)
        for (std::uint32_t i = 0; i < image->width; ++i) {
            const std::uint8_t a = image->alpha(i, j);
            ASSERT_TRUE(a == 0 || a == 255) << "pixel " << i << "," << j << " alpha " << int(a);
            drawn += a == 255;
        }
    // The framed figure covers part of the picture, not all of it.
    EXPECT_GT(drawn, 128u * 96 / 50) << "too few pixels drawn";
    EXPECT_LT(drawn, 128u * 96 / 2) << "too many pixels drawn";
    for (auto [i, j] : {std::pair{0u, 0u}, {127u, 0u}, {0u, 95u}, {127u, 95u}}) {
        const std::size_t p = 4 * (std::size_t(j) * 128 + i);
        EXPECT_EQ(image->rgba[p + 3], 0) << "corner " << i << "," << j << " is not transparent";
    }
    EXPECT_EQ(leftovers(), std::vector<std::string>{"one.png"});  // no temporary file is left
}

TEST_F(cli_render, FramesReportTheirSummaryLine) {
    const fs::path out = dir_ / "crowd.png";
    const RenderRun r = render("'" + kModel + "' '" + out.string() +
                               "' --size 128x96 --instances 4 --frames 3 --time-step 0.2 --loop");
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_EQ(r.out, "");
    static const std::regex line(
        R"(vqm render: 3 frames, 4 instances, 128x96 on [^\n]+: [0-9]+\.[0-9]{2} frames/s; )"
        R"(record [0-9]+\.[0-9] us/frame \(host\), device ([0-9]+\.[0-9] us/frame|n/a)\n)");
    EXPECT_TRUE(std::regex_match(r.err, line)) << r.err;
    auto image = vqm::render::readPng(out);
    ASSERT_TRUE(image) << image.error().message;
    EXPECT_EQ(image->width, 128u);
    EXPECT_EQ(image->height, 96u);
}

// What vqm render draws (vqm's pose + skin recorded into the renderer's frame on the device)
// against the CPU reference: render::skinCrowdOnCpu's triangles under the framing camera of
// their bounds, rasterised in double. At most 0.5 % of the pixels differ. One instance of each of
// two models at two times, and a crowd of four at their own times.
struct CrowdCase {
    std::string file;
    std::uint32_t instances;
    double time, step;
};

TEST_F(cli_render, DeviceSkinnedSilhouettesEqualTheCpuReference) {
    const vqm::render::ImageSize size{160, 120};
    for (const CrowdCase& c :
         {CrowdCase{"CesiumMan.glb", 1, 1.0, 0.0}, CrowdCase{"CesiumMan.glb", 1, 0.25, 0.0},
          CrowdCase{"CesiumMan.glb", 4, 0.5, 0.3}, CrowdCase{"Fox.glb", 1, 0.7, 0.0},
          CrowdCase{"Fox.glb", 1, 2.1, 0.0}}) {
        SCOPED_TRACE(c.file + ", " + std::to_string(c.instances) + " instances");
        const std::string model = std::string(VQM_SOURCE_DIR) + "/tests/data/" + c.file;
        const fs::path out = dir_ / "crowd.png";
        const RenderRun r =
            render("'" + model + "' '" + out.string() + "' --size 160x120 --time " +
                   std::to_string(c.time) + " --instances " + std::to_string(c.instances) +
                   " --time-step " + std::to_string(c.step));
        ASSERT_EQ(r.code, 0) << r.err;
        auto image = vqm::render::readPng(out);
        ASSERT_TRUE(image) << image.error().message;
        auto loaded = vqm::gltf::load(model);
        ASSERT_TRUE(loaded) << loaded.error().message;
        vqm::render::CrowdOptions options;
        options.animation = 0;
        options.time = c.time;
        options.timeStep = c.step;
        options.instances = c.instances;
        auto crowd = vqm::render::skinCrowdOnCpu(*loaded, options);
        ASSERT_TRUE(crowd) << crowd.error().message;
        vqm::render::CameraOptions framing;
        framing.size = size;
        auto camera = vqm::render::makeCamera(framing, vqm::render::boundsOf(crowd->positions));
        ASSERT_TRUE(camera) << camera.error().message;
        const auto compared = vqm::test::compare(*image, vqm::test::silhouette(*crowd, *camera));
        const std::size_t pixels = std::size_t(size.width) * size.height;
        EXPECT_EQ(compared.otherAlpha, 0u);
        EXPECT_GT(compared.drawn, pixels / 50) << "too little drawn to compare";
        EXPECT_LE(double(compared.differing), 0.005 * double(pixels))
            << compared.differing << " of " << pixels << " pixels differ";
    }
}

// Each bad input: its exit code, one "vqm: " line that contains `says`, and no file left.
struct BadInput {
    std::string args;  // after MODEL OUT (or instead of them, with @MODEL@/@OUT@)
    int code;
    std::string says;
};

TEST_F(cli_render, BadInputsLeaveNoFile) {
    fs::create_directory(dir_ / "taken.png");  // a directory where OUT.png should go
    std::ofstream(dir_ / "taken.png" / "inside") << "x";
    const std::string model = "'" + kModel + "'";
    const std::string out = "'" + (dir_ / "out.png").string() + "'";
    const std::vector<BadInput> cases = {
        {"'" + (dir_ / "nosuch.glb").string() + "' " + out, 1, "nosuch.glb"},
        {model + " " + out + " --size 0x96", 2, "--size"},
        {model + " " + out + " --size 128", 2, "--size"},
        {model + " " + out + " --view 1,2,3", 2, "--view"},
        {model + " " + out + " --view 0,1,0,0,0,0", 2, "--view"},
        {model + " " + out + " --fov 0", 2, "--fov"},
        {model + " " + out + " --instances 0", 2, "--instances"},
        {model + " " + out + " --animation nosuch", 2, "--animation"},
        {model + " " + out + " --animation 7", 2, "--animation"},
        {model + " " + out + " --device cpu", 2, "--device cpu"},
        {model + " '" + (dir_ / "no" / "such" / "dir.png").string() + "' --size 16x16", 1,
         "dir.png"},
        {model + " '" + (dir_ / "taken.png").string() + "' --size 16x16", 1, "taken.png"},
    };
    for (const BadInput& c : cases) {
        SCOPED_TRACE(c.args);
        const RenderRun r = render(c.args);
        EXPECT_EQ(r.code, c.code) << r.err;
        EXPECT_EQ(r.out, "");
        EXPECT_EQ(r.err.rfind("vqm: ", 0), 0u) << r.err;
        EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
        EXPECT_NE(r.err.find(c.says), std::string::npos) << r.err;
        EXPECT_EQ(leftovers(), std::vector<std::string>{"taken.png"});
        EXPECT_TRUE(fs::is_directory(dir_ / "taken.png"));
    }
}

}  // namespace
