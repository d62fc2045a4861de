// `vqm pose` and `vqm skin` in process: the JSON fields, the PLY and OBJ output read back and
// compared with the library's posing and skinning, the --instances report, usage errors (exit 2)
// and every invalid model (one line, exit 1, no output file). With Vulkan, the same on the device
// (lavapipe), under the validation layer; those cases fail, never skip, without a device.
#include <sys/stat.h>

#include <fcntl.h>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "vqm/gltf/model.hpp"
#include "vqm/gltf/pose.hpp"
#include "vqm/io/point_file.hpp"
#include "vqm/skinning.hpp"
#include "vqm_cli_test_support.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_gltf_test_support.hpp"

namespace {

using namespace vqm;

std::string dataPath(const char* name) {
    return std::string(VQM_SOURCE_DIR) + "/tests/data/" + name;
}

bool exists(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

// The library's skinned positions (and normals) of primitive 0 in `pose`, in double.
void librarySkinPose(const gltf::Model& m, const Result<gltf::NodePose>& pose,
                     std::vector<glm::vec3>& pos, std::vector<glm::vec3>& nrm,
                     SkinningMethod method = SkinningMethod::linear) {
    ASSERT_TRUE(pose);
    const auto& p = m.primitives[0];
    const auto& skin = m.skins[std::size_t(p.skin)];
    std::vector<VQMd> globals(skin.joints.size());
    ASSERT_TRUE(gltf::gatherJointGlobals<double>(m, p.skin, pose->models, 1, globals));
    std::vector<SkinPaletteStd430> palette(skin.joints.size());
    ASSERT_TRUE(makeSkinPalette<double>(globals, skin.inverseBindMatrices, 1, palette));
    pos.assign(p.vertexCount, glm::vec3(0));
    nrm.assign(p.normals.empty() ? 0 : p.vertexCount, glm::vec3(0));
    SkinningJob<double> job;
    job.mesh = p.view();
    job.jointCount = skin.joints.size();
    job.palette = palette;
    job.positions = pos;
    job.normals = nrm;
    job.method = method;
    ASSERT_TRUE(job.run());
}
void librarySkin(const gltf::Model& m, int animation, double time, std::vector<glm::vec3>& pos,
                 std::vector<glm::vec3>& nrm, SkinningMethod method = SkinningMethod::linear) {
    librarySkinPose(m, gltf::poseNodes(m, {animation, time}, gltf::TimeMode::clamp), pos, nrm,
                    method);
}

double rowMajorError(const nlohmann::json& a, const Mat4<double>& m) {
    double e = 0;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            e = std::max(e, std::abs(a[std::size_t(4 * r + c)].get<double>() - m[c][r]));
    return e;
}

void checkPoseJson(const std::string& json, const gltf::Model& m,
                   const Result<gltf::NodePose>& pose, double tol) {
    const auto j = nlohmann::json::parse(json);
    ASSERT_TRUE(pose);
    const auto& skin = m.skins[0];
    ASSERT_EQ(j["joints"].size(), skin.joints.size());
    for (std::size_t k = 0; k < skin.joints.size(); ++k) {
        SCOPED_TRACE(k);
        const auto& jt = j["joints"][k];
        const std::size_t node = std::size_t(skin.joints[k]);
        EXPECT_EQ(jt["joint"].get<std::size_t>(), k);
        EXPECT_EQ(jt["node"].get<std::size_t>(), node);
        EXPECT_EQ(jt["name"].get<std::string>(), m.nodes[node].name);
        ASSERT_EQ(jt["v"].size(), 3u);
        ASSERT_EQ(jt["q"].size(), 4u);
        ASSERT_EQ(jt["M"].size(), 3u);
        ASSERT_EQ(jt["matrix"].size(), 16u);
        ASSERT_EQ(jt["jointMatrix"].size(), 16u);
        // The fields agree with one another: matrix = [[R(q) M, v], [0, 1]] ...
        const Quat<double> q = quatWXYZ(jt["q"][0].get<double>(), jt["q"][1].get<double>(),
                                        jt["q"][2].get<double>(), jt["q"][3].get<double>());
        EXPECT_NEAR(glm::length(q), 1.0, 1e-6);
        Mat3<double> M;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                M[c][r] = jt["M"][std::size_t(r)][std::size_t(c)].get<double>();
        const Vec3<double> v(jt["v"][0].get<double>(), jt["v"][1].get<double>(),
                             jt["v"][2].get<double>());
        const VQMd fromFields(v, q, M);
        EXPECT_LT(rowMajorError(jt["matrix"], fromFields.toMatrix()),
                  1e-9 * std::max(1.0, glm::length(v)));
        // ... jointMatrix = matrix * inverseBind, and both equal the library's pose.
        const Mat4<double> joint = fromFields.toMatrix() * skin.inverseBindMatrices[k];
        EXPECT_LT(rowMajorError(jt["jointMatrix"], joint), 1e-9 * std::max(1.0, glm::length(v)));
        EXPECT_LT(rowMajorError(jt["matrix"], pose->models[node].toMatrix()),
                  tol * std::max(1.0, glm::length(v)));
    }
}
void checkPoseJson(const std::string& json, const gltf::Model& m, int animation, double time,
                   gltf::TimeMode mode, double tol) {
    checkPoseJson(json, m, gltf::poseNodes(m, {animation, time}, mode), tol);
}

TEST(cli_pose, JsonHoldsEveryJointOfTheSkinOnTheCpu) {
    const gltf::Model m = gltf::load(dataPath("RiggedFigure.glb")).value();
    const auto r =
        test::runTool({"pose", dataPath("RiggedFigure.glb"), "--time", "0.6", "--device", "cpu"});
    ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
    checkPoseJson(r.out, m, 0, 0.6, gltf::TimeMode::clamp, 1e-12);
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["animation"]["index"], 0);
    EXPECT_DOUBLE_EQ(j["animation"]["sampledTime"].get<double>(), 0.6);
    EXPECT_EQ(j["skin"]["joints"], 19);
}

TEST(cli_pose, AnimationByNameLoopAndSkinIndex) {
    const gltf::Model m = gltf::load(dataPath("Fox.glb")).value();
    const double end = m.animations[1].end;
    const std::string fox = dataPath("Fox.glb");
    for (const bool loop : {false, true}) {
        std::vector<std::string_view> args{"pose",     fox,   "--animation", "Walk", "--time=1.0",
                                           "--device", "cpu", "--skin",      "0"};
        if (loop) args.push_back("--loop");
        const auto r = test::runTool(args);
        ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["animation"]["name"], "Walk");
        EXPECT_NEAR(j["animation"]["sampledTime"].get<double>(), loop ? 1.0 - end : end, 1e-12);
        checkPoseJson(r.out, m, 1, 1.0, loop ? gltf::TimeMode::loop : gltf::TimeMode::clamp, 1e-12);
    }
    const auto byIndex =
        test::runTool({"pose", dataPath("Fox.glb"), "--animation", "2", "--device", "cpu"});
    ASSERT_EQ(byIndex.code, cli::ExitCode::success) << byIndex.err;
    EXPECT_EQ(nlohmann::json::parse(byIndex.out)["animation"]["name"], "Run");
    const auto rest =
        test::runTool({"pose", dataPath("Fox.glb"), "--animation", "rest", "--device", "cpu"});
    ASSERT_EQ(rest.code, cli::ExitCode::success) << rest.err;
    EXPECT_TRUE(nlohmann::json::parse(rest.out)["animation"].is_null());
}

// --layer: the JSON names the layers and holds the library's blended pose (double on the CPU,
// float on the device); one layer of any weight is its clip.
TEST(cli_pose, LayersHoldTheLibrarysBlendedPose) {
    const std::string fox = dataPath("Fox.glb");
    const gltf::Model m = gltf::load(fox).value();
    const std::vector<gltf::PoseLayer> layers = {{1, 0.4, 1.0}, {2, 0.2, 3.0}};
    std::vector<std::pair<const char*, double>> devices = {{"cpu", 1e-12}};
#if VQM_TEST_GPU
    devices.push_back({"gpu", 2e-5});
#endif
    for (const auto& [device, tol] : devices) {
        SCOPED_TRACE(device);
        const auto r = test::runTool(
            {"pose", fox, "--layer", "Walk:0.4:1", "--layer", "2:0.2:3", "--device", device});
        ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
        EXPECT_TRUE(r.err.empty()) << r.err;
        checkPoseJson(r.out, m, gltf::poseNodes(m, layers, gltf::TimeMode::clamp), tol);
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_TRUE(j["animation"].is_null());
        ASSERT_EQ(j["layers"].size(), 2u);
        EXPECT_EQ(j["layers"][0]["name"], "Walk");
        EXPECT_EQ(j["layers"][1]["index"], 2);
        EXPECT_DOUBLE_EQ(j["layers"][1]["weight"].get<double>(), 3.0);
    }
    const auto one = test::runTool({"pose", fox, "--layer", "Walk:0.4:0.25", "--device", "cpu"});
    ASSERT_EQ(one.code, cli::ExitCode::success) << one.err;
    checkPoseJson(one.out, m, 1, 0.4, gltf::TimeMode::clamp, 1e-12);
}

#if VQM_TEST_GPU
TEST(cli_pose, DeviceJsonMatchesTheCpuReference) {
    for (const char* file : {"CesiumMan.glb", "RiggedSimple.gltf"}) {
        SCOPED_TRACE(file);
        const gltf::Model m = gltf::load(dataPath(file)).value();
        const auto r = test::runTool({"pose", dataPath(file), "--time", "0.7", "--device", "gpu"});
        ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
        EXPECT_TRUE(r.err.empty()) << r.err;  // validation on: no message
        EXPECT_NE(nlohmann::json::parse(r.out)["device"].get<std::string>().find("float"),
                  std::string::npos);
        checkPoseJson(r.out, m, 0, 0.7, gltf::TimeMode::clamp, 2e-5);
    }
}
#endif

// `vqm skin MODEL OUT.ply` on `device`, read back by vqm_io's PLY reader, against the library's
// double-precision posing and skinning.
void checkPly(const char* device, double tol, const char* method = "lbs") {
    const std::string out =
        test::tempDir("vqm_cli_skin") + "/cesium_" + device + "_" + method + ".ply";
    const auto r = test::runTool({"skin", dataPath("CesiumMan.glb"), out, "--time", "1.25",
                                  "--device", device, "--method", method});
    ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    const gltf::Model m = gltf::load(dataPath("CesiumMan.glb")).value();
    std::vector<glm::vec3> pos, nrm;
    librarySkin(
        m, 0, 1.25, pos, nrm,
        std::string(method) == "dqs" ? SkinningMethod::dualQuaternion : SkinningMethod::linear);

    const int fd = ::open(out.c_str(), O_RDONLY);
    ASSERT_GE(fd, 0);
    auto reader = io::openPointReader(fd, out, io::specFromPath(out).value());
    ASSERT_TRUE(reader) << reader.error().message;
    const io::PointLayout& layout = (*reader)->layout();
    ASSERT_TRUE(layout.normals);
    ASSERT_EQ(layout.count.value(), 3273u);
    ASSERT_EQ(layout.elements.size(), 2u);
    EXPECT_EQ(layout.elements[1].name, "face");
    EXPECT_EQ(layout.elements[1].count, 14016u / 3);
    io::PointBatch batch;
    ASSERT_TRUE((*reader)->read(batch, 1u << 20));
    ::close(fd);
    ASSERT_EQ(batch.size(), 3273u);
    double worst = 0, worstN = 0;
    for (std::size_t v = 0; v < batch.size(); ++v)
        for (int c = 0; c < 3; ++c) {
            worst = std::max(worst, std::abs(batch.xyz[3 * v + std::size_t(c)] - pos[v][c]));
            worstN = std::max(worstN, std::abs(batch.normals[3 * v + std::size_t(c)] - nrm[v][c]));
        }
    EXPECT_LT(worst, tol);  // float posing and skinning against double
    EXPECT_LT(worstN, 10 * tol);
}

TEST(cli_skin, PlyReadsBackAsTheLibrarysSkinnedMesh) {
    checkPly("cpu", 1e-5);
}

// --method dqs: the library's dual-quaternion skin (in double) of the same pose; and it differs
// from the linear blend where CesiumMan's joints blend rotations (so the option is not ignored).
TEST(cli_skin, DqsPlyReadsBackAsTheLibrarysDualQuaternionSkin) {
    checkPly("cpu", 1e-5, "dqs");
    checkPly("auto", 1e-5, "dqs");  // auto runs dqs on the CPU
    const gltf::Model m = gltf::load(dataPath("CesiumMan.glb")).value();
    std::vector<glm::vec3> lbs, dqs, n;
    librarySkin(m, 0, 1.25, lbs, n);
    librarySkin(m, 0, 1.25, dqs, n, SkinningMethod::dualQuaternion);
    double most = 0;
    for (std::size_t v = 0; v < lbs.size(); ++v)
        most = std::max(most, double(glm::length(lbs[v] - dqs[v])));
    EXPECT_GT(most, 1e-3) << "DQS and LBS should differ somewhere on CesiumMan at 1.25 s";
}

#if VQM_TEST_GPU
TEST(cli_skin, PlyOnTheDeviceReadsBackAsTheLibrarysSkinnedMesh) {
    checkPly("gpu", 2e-5);
}
#endif

// --layer on vqm skin: the PLY's positions are the library's skin of the blended pose.
TEST(cli_skin, LayersSkinTheLibrarysBlendedPose) {
    const std::string fox = dataPath("Fox.glb");
    const std::string out = test::tempDir("vqm_cli_skin") + "/fox_layers.ply";
    const auto r = test::runTool(
        {"skin", fox, out, "--layer", "Walk:0.4:1", "--layer", "Run:0.2:3", "--device", "cpu"});
    ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
    const gltf::Model m = gltf::load(fox).value();
    const std::vector<gltf::PoseLayer> layers = {{1, 0.4, 1.0}, {2, 0.2, 3.0}};
    std::vector<glm::vec3> pos, nrm, walk;
    librarySkinPose(m, gltf::poseNodes(m, layers, gltf::TimeMode::clamp), pos, nrm);
    librarySkin(m, 1, 0.4, walk, nrm);
    const int fd = ::open(out.c_str(), O_RDONLY);
    ASSERT_GE(fd, 0);
    auto reader = io::openPointReader(fd, out, io::specFromPath(out).value());
    ASSERT_TRUE(reader) << reader.error().message;
    io::PointBatch batch;
    ASSERT_TRUE((*reader)->read(batch, 1u << 20));
    ::close(fd);
    ASSERT_EQ(batch.size(), pos.size());
    double worst = 0, fromWalk = 0;
    for (std::size_t v = 0; v < batch.size(); ++v) {
        const Vec3<double> x(batch.xyz[3 * v], batch.xyz[3 * v + 1], batch.xyz[3 * v + 2]);
        const Vec3<double> p(pos[v]);
        worst = std::max(worst, glm::length(x - p) / (1 + glm::length(p)));
        fromWalk = std::max(fromWalk, glm::length(x - Vec3<double>(walk[v])));
    }
    // Float posing (24 levels of translations near 50 units) and skinning against double.
    EXPECT_LT(worst, 1e-5);
    EXPECT_GT(fromWalk, 0.1) << "the Run layer should move the fox";
}

// A triangle strip of four vertices skins into an OBJ with its two triangles as faces, in the
// strip's winding (the loader triangulates strips and fans).
TEST(cli_skin, StripsAreWrittenWithTheirFaces) {
    const std::string dir = test::tempDir("vqm_cli_skin");
    test::SkinnedTriangle strip;
    strip.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    strip.joints.assign(16, 0);
    strip.weights = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    strip.indices = {};
    strip.mode = 5;
    test::writeBytes(dir + "/strip.gltf", strip.build().gltf());
    const std::string out = dir + "/strip.obj";
    const auto r = test::runTool({"skin", dir + "/strip.gltf", out, "--animation", "rest"});
    ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;  // no "without faces" warning
    std::ifstream in(out);
    std::string line;
    std::vector<std::string> faces;
    while (std::getline(in, line))
        if (line.rfind("f ", 0) == 0) faces.push_back(line);
    EXPECT_EQ(faces, (std::vector<std::string>{"f 1 2 3", "f 2 4 3"}));
}

TEST(cli_skin, ObjHasEveryVertexAndTriangle) {
    const std::string out = test::tempDir("vqm_cli_skin") + "/fox.obj";
    const auto r = test::runTool({"skin", dataPath("Fox.glb"), out, "--animation", "Run", "--time",
                                  "0.4", "--device", "cpu"});
    ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
    const gltf::Model m = gltf::load(dataPath("Fox.glb")).value();
    std::vector<glm::vec3> pos, nrm;
    librarySkin(m, 2, 0.4, pos, nrm);
    std::istringstream in(test::readBytes(out));
    std::string line;
    std::size_t v = 0, f = 0, vn = 0;
    double worst = 0;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string tag;
        ls >> tag;
        if (tag == "v") {
            double x, y, z;
            ls >> x >> y >> z;
            ASSERT_LT(v, pos.size());
            worst = std::max(
                {worst, std::abs(x - pos[v].x), std::abs(y - pos[v].y), std::abs(z - pos[v].z)});
            ++v;
        } else if (tag == "vn") {
            ++vn;
        } else if (tag == "f") {
            std::size_t a, b, c;
            ls >> a >> b >> c;
            EXPECT_EQ(a, 3 * f + 1);  // Fox is unindexed: triangle f is vertices 3f..3f+2
            ++f;
        }
    }
    EXPECT_EQ(v, 1728u);
    EXPECT_EQ(vn, 0u);  // Fox has no normals
    EXPECT_EQ(f, 576u);
    EXPECT_LT(worst, 1e-5 * 100);  // Fox is about 100 units tall
}

TEST(cli_skin, InstancesReportVerticesPerSecond) {
    std::vector<std::string> devices{"cpu"};
#if VQM_TEST_GPU
    devices.push_back("gpu");
#endif
    for (const std::string& d : devices) {
        SCOPED_TRACE(d);
        const auto r = test::runTool({"skin", dataPath("CesiumMan.glb"), "--instances", "40",
                                      "--time-step", "0.05", "--loop", "--device", d});
        ASSERT_EQ(r.code, cli::ExitCode::success) << r.err;
        EXPECT_TRUE(r.err.empty()) << r.err;
        EXPECT_NE(r.out.find("40 instances x 3273 vertices (1 primitive) = 130920 vertices"),
                  std::string::npos)
            << r.out;
        EXPECT_NE(r.out.find("vertices/s"), std::string::npos) << r.out;
        EXPECT_NE(r.out.find("joints/s"), std::string::npos) << r.out;
        EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    }
}

TEST(cli_skin, UsageErrorsExitTwo) {
    const std::string model = dataPath("RiggedSimple.glb");
    const std::string out = test::tempDir("vqm_cli_skin") + "/usage.ply";
    const std::string stl = test::tempDir("vqm_cli_skin") + "/x.stl";
    std::vector<std::vector<std::string_view>> cases{
        {"skin", model},
        {"skin", model, stl},
        {"skin", model, out, "--time", "soon"},
        {"skin", model, out, "--time-step", "0.1"},
        {"skin", model, "--instances", "0"},
        {"skin", model, out, "--skin", "0"},
        {"skin", model, out, "--method", "dq"},
        {"skin", model, out, "--method", "dqs", "--device", "gpu"},
        {"pose"},
        {"pose", model, "--instances", "3"},
        {"pose", model, "--animation", "Dance"},
        {"pose", model, "--time"},
        {"pose", model, "--layer", "0:0:-1"},
        {"pose", model, "--layer", "0:0:nan"},
        {"pose", model, "--layer", "0"},
        {"pose", model, "--layer", "0:soon:1"},
        {"pose", model, "--layer", "Dance:0:1"},
        {"pose", model, "--layer", "0:0:1", "--time", "1"},
        {"skin", model, out, "--layer", "0:0:1", "--animation", "0"},
        {"pose", model, "--layer", "0:0:1", "--layer", "0:0:1", "--layer", "0:0:1", "--layer",
         "0:0:1", "--layer", "0:0:1"},
    };
#if VQM_TEST_GPU
    // A device name that matches none is a typo (usage); without Vulkan it is a failure.
    cases.push_back({"pose", model, "--device", "no-such-device-anywhere"});
#endif
    for (const auto& args : cases) {
        std::string joined;
        for (auto a : args) joined += std::string(a) + " ";
        SCOPED_TRACE(joined);
        const auto r = test::runTool(args);
        EXPECT_EQ(r.code, cli::ExitCode::usage) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("vqm: ", 0), 0u) << r.err;
    }
    EXPECT_FALSE(exists(out));
    const auto help = test::runTool({"help", "skin"});
    EXPECT_EQ(help.code, cli::ExitCode::success);
    EXPECT_NE(help.out.find("--instances K"), std::string::npos);
}

TEST(cli_skin, InvalidModelsGiveOneLineAndExitOne) {
    const std::string dir = test::tempDir("vqm_cli_skin");
    for (const test::BrokenModel& b : test::brokenModels()) {
        SCOPED_TRACE(b.name);
        const bool glb = b.contents.rfind("glTF", 0) == 0;
        const std::string path = dir + "/" + b.name + (glb ? ".glb" : ".gltf");
        test::writeBytes(path, b.contents);
        const std::string out = dir + "/" + b.name + ".ply";
        for (const bool skin : {false, true}) {
            const auto r = skin ? test::runTool({"skin", path, out, "--device", "cpu"})
                                : test::runTool({"pose", path, "--device", "cpu"});
            EXPECT_EQ(r.code, cli::ExitCode::failure) << r.err;
            EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
            EXPECT_EQ(r.err.rfind("vqm: " + path + ": ", 0), 0u) << r.err;
            EXPECT_NE(r.err.find(b.says), std::string::npos) << r.err;
            EXPECT_TRUE(r.out.empty());
        }
        EXPECT_FALSE(exists(out));
    }
    const auto missing = test::runTool({"pose", dir + "/no_such_model.glb"});
    EXPECT_EQ(missing.code, cli::ExitCode::failure);
    EXPECT_NE(missing.err.find("cannot open"), std::string::npos) << missing.err;
}

}  // namespace
