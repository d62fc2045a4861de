// --device, --verify and `vqm devices`, in process: the option parser, the choice on made-up
// machines (a real GPU, only lavapipe, no Vulkan), and, where vqm is built with Vulkan, the real
// runs on this machine's lavapipe with the Khronos validation layer on (VQM_VALIDATION=1, any
// message fails the command): the GPU in float and in double (the local-origin strategy) and the
// native CPU path against the CPU reference within the bound of --help, --verify, bad indices
// and names, auto's choice, and a machine without a Vulkan driver. The GPU tests fail, never
// skip, when lavapipe is missing.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "device_option.hpp"
#include "engines.hpp"
#if VQM_CLI_GPU
#include "gpu_engine.hpp"
#include "vqm/gpu/transform_points.hpp"
#endif
#include "vqm_cli_test_support.hpp"
#include "vqm_test_support.hpp"

namespace vqm::cli {
namespace {

using vqm::test::runTool;
using vqm::test::TempFile;
using vqm::test::ToolRun;

using Args = std::vector<std::string_view>;
using Type = DeviceCandidate::Type;

std::size_t lines(const std::string& s) {
    return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

bool has(const std::string& s, std::string_view what) {
    return s.find(what) != std::string::npos;
}

// Sets an environment variable for one scope.
class ScopedEnv {
  public:
    ScopedEnv(const char* name, const char* value) : name_(name) {
        if (const char* old = std::getenv(name)) {
            had_ = true;
            old_ = old;
        }
        ::setenv(name, value, 1);
    }
    ~ScopedEnv() {
        if (had_)
            ::setenv(name_, old_.c_str(), 1);
        else
            ::unsetenv(name_);
    }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

  private:
    const char* name_;
    bool had_ = false;
    std::string old_;
};

// ---------------------------------------------------------------------------------------------
// The option.

TEST(cli_device_option, ParsesEveryForm) {
    using By = DeviceChoice::By;
    struct Case {
        std::string_view value;
        By by;
        std::uint32_t index;
        std::string name;
    };
    for (const Case& c :
         {Case{"auto", By::automatic, 0, ""}, Case{"cpu", By::cpu, 0, ""},
          Case{"gpu", By::gpu, 0, ""}, Case{"0", By::index, 0, ""}, Case{"17", By::index, 17, ""},
          Case{"llvmpipe", By::name, 0, "llvmpipe"},
          Case{"NVIDIA H100", By::name, 0, "NVIDIA H100"}, Case{"GPU", By::name, 0, "GPU"}}) {
        auto d = parseDeviceChoice(c.value);
        ASSERT_TRUE(d.ok()) << c.value;
        EXPECT_EQ(d->by, c.by) << c.value;
        EXPECT_EQ(d->index, c.index) << c.value;
        EXPECT_EQ(d->name, c.name) << c.value;
        EXPECT_EQ(d->text(), c.value);
    }
    // Both forms, among the transform options of vqm apply; the default is auto.
    for (const Args& args : {Args{"--device", "gpu", "--scale", "2"},
                             Args{"--scale", "2", "--device=gpu", "--summary"}}) {
        auto o = parseApplyOptions(args);
        ASSERT_TRUE(o.ok()) << o.error().message;
        EXPECT_EQ(o->device.by, By::gpu);
        EXPECT_EQ(o->chain.steps.size(), 1u);
    }
    auto d = parseApplyOptions(Args{"--translate", "1,2,3"});
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d->device.by, By::automatic);
    EXPECT_FALSE(d->verify);
    auto v = parseApplyOptions(Args{"--verify", "--device", "1"});
    ASSERT_TRUE(v.ok());
    EXPECT_TRUE(v->verify);
    EXPECT_EQ(v->device.by, By::index);
    EXPECT_EQ(v->device.index, 1u);
}

TEST(cli_device_option, ErrorsAreUsageErrors) {
    const std::vector<std::pair<Args, std::string>> cases{
        {{"--device"}, "--device needs a value"},
        {{"--device="}, "--device needs a value"},
        {{"--device", "--summary"}, "got the option '--summary'"},
        {{"--device", "cpu", "--device", "gpu"}, "--device given twice"},
        {{"--device", "99999999999"}, "out of range"},
        {{"--device", "  "}, "blank name"},
        {{"--verify", "--verify"}, "--verify given twice"},
        {{"--verify=yes"}, "--verify takes no value"},
    };
    for (const auto& [args, message] : cases) {
        auto o = parseApplyOptions(args);
        ASSERT_FALSE(o.ok()) << message;
        EXPECT_EQ(o.error().code, Errc::invalid_argument);
        EXPECT_TRUE(has(o.error().message, message)) << o.error().message;
        Args apply{"apply"};
        apply.insert(apply.end(), args.begin(), args.end());
        const ToolRun r = runTool(apply, "1 2 3\n");
        EXPECT_EQ(r.code, ExitCode::usage) << message;
        EXPECT_EQ(r.out, "");
        EXPECT_EQ(lines(r.err), 1u) << r.err;
    }
}

TEST(cli_device_option, HelpDescribesDeviceVerifyAndDevices) {
    for (const Args& args : {Args{"apply", "--help"}, Args{"--help"}}) {
        const ToolRun r = runTool(args);
        EXPECT_EQ(r.code, ExitCode::success);
        for (const char* text : {"--device auto", "--device cpu", "--device gpu", "INDEX", "NAME",
                                 "VQM_VALIDATION", "lavapipe"})
            EXPECT_TRUE(has(r.out, text)) << text;
    }
    const ToolRun a = runTool({"apply", "--help"});
    for (const char* text : {"--verify", "16 eps (|v|_inf + ||M||_F |r|_2)", "local origin"})
        EXPECT_TRUE(has(a.out, text)) << text;
    EXPECT_TRUE(has(runTool({"--help"}).out, "vqm devices"));
    for (const Args& args : {Args{"devices", "--help"}, Args{"help", "devices"}}) {
        const ToolRun d = runTool(args);
        EXPECT_EQ(d.code, ExitCode::success);
        EXPECT_TRUE(has(d.out, "maxStorageBufferRange")) << d.out;
    }
    const ToolRun bad = runTool({"devices", "extra"});
    EXPECT_EQ(bad.code, ExitCode::usage);
    EXPECT_EQ(lines(bad.err), 1u);
}

// ---------------------------------------------------------------------------------------------
// The choice on made-up machines.

DeviceInventory machine(std::vector<DeviceCandidate> devices) {
    DeviceInventory inv;
    inv.devices = std::move(devices);
    return inv;
}
const DeviceCandidate kLavapipe{0, "llvmpipe (LLVM 15.0.6, 256 bits)", Type::cpu, ""};

DevicePlan plan(std::string_view choice, const DeviceInventory& inv) {
    auto c = parseDeviceChoice(choice);
    EXPECT_TRUE(c.ok());
    auto p = chooseDevice(*c, inv);
    EXPECT_TRUE(p.ok()) << choice << ": " << (p.ok() ? "" : p.error().message);
    return p.ok() ? *p : DevicePlan{};
}

Error planError(std::string_view choice, const DeviceInventory& inv) {
    auto c = parseDeviceChoice(choice);
    EXPECT_TRUE(c.ok());
    auto p = chooseDevice(*c, inv);
    EXPECT_FALSE(p.ok()) << choice << " chose " << (p.ok() ? p->why : "");
    if (p.ok()) return Error{};
    EXPECT_FALSE(has(p.error().message, "\n")) << "not one line: " << p.error().message;
    return p.error();
}

TEST(cli_device_choice, AutoTakesARealGpuElseTheCpuPath) {
    using Target = DevicePlan::Target;
    // Only lavapipe: the native CPU path, and it says why.
    const DevicePlan soft = plan("auto", machine({kLavapipe}));
    EXPECT_EQ(soft.target, Target::cpu);
    EXPECT_TRUE(has(soft.why, "software")) << soft.why;
    EXPECT_TRUE(has(soft.why, "llvmpipe")) << soft.why;
    // A discrete GPU beside lavapipe, whatever the order; an integrated one; a virtual one.
    for (const auto& inv : {machine({kLavapipe, {1, "NVIDIA H100 80GB HBM3", Type::discrete, ""}}),
                            machine({{0, "NVIDIA H100 80GB HBM3", Type::discrete, ""},
                                     {1, "llvmpipe", Type::cpu, ""}}),
                            machine({{0, "Intel UHD", Type::integrated, ""},
                                     {1, "NVIDIA H100", Type::discrete, ""}})}) {
        const DevicePlan p = plan("auto", inv);
        EXPECT_EQ(p.target, Target::vulkan);
        EXPECT_TRUE(has(inv.devices[p.index].name, "H100")) << p.why;
        EXPECT_TRUE(has(p.why, "real GPU")) << p.why;
    }
    EXPECT_EQ(plan("auto", machine({kLavapipe, {1, "Intel UHD", Type::integrated, ""}})).index, 1u);
    EXPECT_EQ(plan("auto", machine({{0, "virgl", Type::virtual_gpu, ""}})).target, Target::vulkan);
    // A refused real GPU does not count.
    const DevicePlan refused =
        plan("auto", machine({{0, "old GPU", Type::discrete, "no compute queue"},
                              {1, "llvmpipe", Type::cpu, ""}}));
    EXPECT_EQ(refused.target, Target::cpu);
    // No Vulkan driver: the CPU path, and it says so.
    DeviceInventory none;
    none.vulkanError = "no Vulkan device found: is mesa-vulkan-drivers (lavapipe) installed?";
    const DevicePlan n = plan("auto", none);
    EXPECT_EQ(n.target, Target::cpu);
    EXPECT_TRUE(has(n.why, "no Vulkan device")) << n.why;
    DeviceInventory unbuilt;
    unbuilt.vulkanBuilt = false;
    EXPECT_EQ(plan("auto", unbuilt).target, Target::cpu);
    EXPECT_TRUE(has(plan("auto", unbuilt).why, "without Vulkan"));
    // cpu needs no Vulkan at all.
    EXPECT_EQ(plan("cpu", unbuilt).target, Target::cpu);
    EXPECT_EQ(plan("cpu", none).target, Target::cpu);
}

TEST(cli_device_choice, GpuIndexAndName) {
    using Target = DevicePlan::Target;
    const DeviceInventory soft = machine({kLavapipe});
    const DeviceInventory two =
        machine({kLavapipe,
                 {1, "NVIDIA H100 80GB HBM3", Type::discrete, ""},
                 {2, "Old GPU", Type::discrete, "Vulkan 1.0.0 is below the 1.1 that vqm needs"}});
    // gpu: lavapipe where it is the only one, the best device otherwise.
    EXPECT_EQ(plan("gpu", soft).target, Target::vulkan);
    EXPECT_EQ(plan("gpu", soft).index, 0u);
    EXPECT_EQ(plan("gpu", two).index, 1u);
    // INDEX and NAME (a case-insensitive substring).
    EXPECT_EQ(plan("0", two).index, 0u);
    EXPECT_EQ(plan("1", two).index, 1u);
    EXPECT_EQ(plan("LLVMpipe", two).index, 0u);
    EXPECT_EQ(plan("h100", two).index, 1u);
    // Bad usage: no such index or name, an ambiguous name; the message lists the devices.
    for (const char* c : {"3", "radeon"}) {
        const Error e = planError(c, two);
        EXPECT_EQ(e.code, Errc::invalid_argument) << c;
        EXPECT_TRUE(has(e.message, "[0] llvmpipe")) << e.message;
        EXPECT_TRUE(has(e.message, "[1] NVIDIA H100")) << e.message;
    }
    EXPECT_TRUE(has(planError("3", two).message, "no Vulkan device has index 3"));
    const Error ambiguous = planError(
        "gpu ", machine({{0, "A gpu X", Type::discrete, ""}, {1, "B gpu Y", Type::discrete, ""}}));
    EXPECT_EQ(ambiguous.code, Errc::invalid_argument);
    EXPECT_TRUE(has(ambiguous.message, "matches 2 devices")) << ambiguous.message;
    // A device that exists but cannot run vqm, and no usable device, are failures.
    EXPECT_EQ(planError("2", two).code, Errc::device);
    EXPECT_TRUE(has(planError("old", two).message, "below the 1.1"));
    EXPECT_EQ(planError("gpu", machine({{0, "x", Type::cpu, "no compute queue"}})).code,
              Errc::device);
    DeviceInventory none;
    none.vulkanError = "no Vulkan device found: is mesa-vulkan-drivers (lavapipe) installed?";
    for (const char* c : {"gpu", "0", "llvmpipe"}) {
        const Error e = planError(c, none);
        EXPECT_EQ(e.code, Errc::device);
        EXPECT_TRUE(has(e.message, "no Vulkan device found")) << e.message;
    }
    DeviceInventory unbuilt;
    unbuilt.vulkanBuilt = false;
    EXPECT_EQ(planError("gpu", unbuilt).code, Errc::unsupported);
    EXPECT_TRUE(has(planError("gpu", unbuilt).message, "VQM_BUILD_GPU=OFF"));
}

// ---------------------------------------------------------------------------------------------
// --verify, with an engine that is wrong on purpose.

class OffByEngine final : public TypedPointEngine<OffByEngine> {
  public:
    double delta = 0.0;
    std::string_view name() const override { return "off-by engine"; }

    template <typename T>
    Status run(const BasicVQM<T>& t, std::span<T> xyz) {
        for (std::size_t i = 0; i < xyz.size(); i += 3) {
            const Vec3<T> p = t * Vec3<T>(xyz[i], xyz[i + 1], xyz[i + 2]);
            xyz[i] = p.x + static_cast<T>(i == 3 ? delta : 0.0);
            xyz[i + 1] = p.y;
            xyz[i + 2] = p.z;
        }
        return {};
    }
};

ToolRun applyWith(const Args& args, PointEngine& engine, std::string_view input) {
    auto o = parseApplyOptions(args);
    EXPECT_TRUE(o.ok());
    auto chain = resolveForApply(o->chain, o->precision);
    EXPECT_TRUE(chain.ok());
    TempFile in(input), out, err;
    const ExitCode code = runApply(*o, *chain, engine, StreamFds{in.fd(), out.fd(), err.fd()});
    return {code, out.contents(), err.contents()};
}

TEST(cli_verify, ReportsTheLargestDifferenceAndFailsBeyondTheBound) {
    const std::string input = "1 2 3\n10 20 30\n-5 0 5\n";
    const Args args{"--rotate", "1,2,3,40", "--translate", "1,0,0", "--verify", "--summary"};
    OffByEngine exact;
    const ToolRun ok = applyWith(args, exact, input);
    EXPECT_EQ(ok.code, ExitCode::success) << ok.err;
    EXPECT_TRUE(has(ok.err, "verify: largest difference from the CPU reference ")) << ok.err;
    EXPECT_TRUE(has(ok.err, "(pass)")) << ok.err;
    EXPECT_EQ(lines(ok.err), 1u);
    // 1e-9 at |r| = 37: far beyond 16 * 2^-52 * 38, the double bound.
    OffByEngine wrong;
    wrong.delta = 1e-9;
    const ToolRun bad = applyWith(args, wrong, input);
    EXPECT_EQ(bad.code, ExitCode::failure);
    EXPECT_TRUE(has(bad.err, "largest difference from the CPU reference 1e-09 absolute"))
        << bad.err;
    EXPECT_TRUE(has(bad.err, "(FAIL)")) << bad.err;
    EXPECT_TRUE(has(bad.err,
                    "vqm: --verify: 1 of 9 coordinates differ from the CPU reference by "
                    "more than the bound"))
        << bad.err;
    EXPECT_TRUE(has(bad.err, "first at point 2")) << bad.err;
    EXPECT_EQ(bad.out.size() > 0, true);  // the output is written; the status says it is wrong
    // In float the same 1e-9 is within 16 * 2^-23 * 38.
    Args fl = args;
    fl.push_back("--precision");
    fl.push_back("float");
    EXPECT_EQ(applyWith(fl, wrong, input).code, ExitCode::success);
    // Without --summary, a failing --verify still fails, with one line.
    const ToolRun quiet = applyWith({"--translate", "1,0,0", "--verify"}, wrong, input);
    EXPECT_EQ(quiet.code, ExitCode::failure);
    EXPECT_EQ(lines(quiet.err), 1u) << quiet.err;
    // inf and nan inputs are not compared.
    const ToolRun nonFinite = applyWith(args, exact, "inf 0 0\nnan 1 2\n1 2 3\n");
    EXPECT_EQ(nonFinite.code, ExitCode::success) << nonFinite.err;
}

// ---------------------------------------------------------------------------------------------
// The native CPU path (every build).

// Points, their text, and the exact (double matrix) results of a chain.
struct KnownPoints {
    std::vector<Vec3<double>> in;
    std::string text;
};
KnownPoints knownPoints(std::size_t n, double centre, double extent, std::uint64_t seed) {
    test::Random rng(seed);
    KnownPoints k;
    // The README example's point and the origin first (moved by the centre), then random ones.
    k.in = {Vec3<double>(centre + 1.0), Vec3<double>(centre)};
    for (std::size_t i = 2; i < n; ++i)
        k.in.push_back(Vec3<double>(centre) + rng.vec(-extent, extent));
    char buf[128];
    for (const auto& p : k.in) {
        std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", p.x, p.y, p.z);
        k.text += buf;
    }
    return k;
}

std::vector<Vec3<double>> parsePoints(const std::string& text) {
    std::vector<Vec3<double>> out;
    const char* p = text.c_str();
    while (*p) {
        char* e = nullptr;
        Vec3<double> v;
        for (int k = 0; k < 3; ++k) {
            v[k] = std::strtod(p, &e);
            p = e;
        }
        out.push_back(v);
        while (*p == '\n' || *p == ' ') ++p;
    }
    return out;
}

const Args kChain{"--scale", "2,1,0.5", "--rotate", "0,0,1,30", "--translate",
                  "10,0,0",  "--then",  "--rotate", "1,0,0,90"};

// Checks every output point against the double oracle within `bound(r)` and returns the worst
// ratio difference / bound.
template <typename Bound>
double expectWithin(const KnownPoints& k, const std::string& out, Bound bound) {
    const auto chain = resolve(parseTransformChain(kChain).value()).value();
    const glm::dmat4 m = test::oracleMatrix(chain);
    const auto got = parsePoints(out);
    EXPECT_EQ(got.size(), k.in.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < std::min(got.size(), k.in.size()); ++i) {
        const Vec3<double> want = test::applyMatrix(m, k.in[i]);
        for (int c = 0; c < 3; ++c)
            worst = std::max(worst, std::abs(got[i][c] - want[c]) / bound(k.in[i]));
    }
    EXPECT_LE(worst, 1.0);
    return worst;
}

// 16 eps (|v|_inf + ||M||_F |r|), the bound of --help, for kChain.
double helpBound(double eps, const Vec3<double>& r) {
    const auto t = resolve(parseTransformChain(kChain).value()).value();
    double f = 0.0;
    for (int c = 0; c < 3; ++c)
        for (int row = 0; row < 3; ++row) f += t.M()[c][row] * t.M()[c][row];
    const double v = std::max({std::abs(t.v().x), std::abs(t.v().y), std::abs(t.v().z)});
    return 16.0 * eps * (v + std::sqrt(f) * glm::length(r));
}

Args withArgs(Args a, const Args& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

TEST(cli_device_cpu, NativeMatchesTheReferenceInBothPrecisions) {
    const KnownPoints k = knownPoints(70000, 0.0, 50.0, 31);  // two batches
    for (const char* precision : {"float", "double"}) {
        const ToolRun r = runTool(
            withArgs(withArgs({"apply"}, kChain),
                     {"--device", "cpu", "--precision", precision, "--verify", "--summary"}),
            k.text);
        ASSERT_EQ(r.code, ExitCode::success) << r.err;
        EXPECT_TRUE(has(r.err, "cpu native (")) << r.err;
        EXPECT_TRUE(has(r.err, " threads")) << r.err;
        EXPECT_TRUE(has(r.err, "(pass)")) << r.err;
        EXPECT_FALSE(has(r.err, "auto:")) << r.err;  // said only when auto chose
        const double eps = precision[0] == 'f' ? std::numeric_limits<float>::epsilon()
                                               : std::numeric_limits<double>::epsilon();
        // Float: the input itself is rounded to float first (|r| eps / 2 more).
        expectWithin(k, r.out, [&](const Vec3<double>& p) { return helpBound(eps, p) * 1.25; });
    }
}

#if VQM_CLI_GPU
// ---------------------------------------------------------------------------------------------
// This machine's Vulkan devices: lavapipe must be there (the tests fail, not skip, without it).

bool lavapipePresent() {
    const DeviceInventory inv = probeDevices();
    for (const auto& d : inv.devices)
        if (d.type == Type::cpu && has(d.name, "llvmpipe") && d.refusal.empty()) return true;
    return false;
}

bool realGpuPresent() {
    for (const auto& d : probeDevices().devices)
        if ((d.type == Type::discrete || d.type == Type::integrated ||
             d.type == Type::virtual_gpu) &&
            d.refusal.empty())
            return true;
    return false;
}

class cli_device_gpu : public ::testing::Test {
  protected:
    void SetUp() override {
        ASSERT_TRUE(lavapipePresent())
            << "no lavapipe Vulkan device: install mesa-vulkan-drivers (scripts/setup.sh)";
    }
    // VQM_VALIDATION=1: the Khronos validation layer, any message an error.
    ScopedEnv validation_{"VQM_VALIDATION", "1"};
};

TEST_F(cli_device_gpu, DevicesListsLavapipeAndSaysWhatAutoChooses) {
    const ToolRun r = runTool({"devices"});
    ASSERT_EQ(r.code, ExitCode::success) << r.err;
    EXPECT_EQ(r.err, "");
    for (const char* text :
         {"Vulkan devices: ", "llvmpipe", "type:", "cpu (a software device)",
          "driver:", "Vulkan API:", "memory heaps:", "device-local", "maxStorageBufferRange:",
          "maxComputeWorkGroupCount:", "unified memory:", "usable:", "CPU: native path", "auto: "})
        EXPECT_TRUE(has(r.out, text)) << text << "\n" << r.out;
    if (!realGpuPresent()) {
        EXPECT_TRUE(has(r.out, "auto: the CPU path; the only usable Vulkan device")) << r.out;
    }
    // With --device: what it resolves to.
    const ToolRun g = runTool({"devices", "--device", "llvmpipe"});
    EXPECT_EQ(g.code, ExitCode::success) << g.err;
    EXPECT_TRUE(has(g.out, "--device llvmpipe: Vulkan device [")) << g.out;
    const ToolRun bad = runTool({"devices", "--device", "nosuchdevice"});
    EXPECT_EQ(bad.code, ExitCode::usage);
    EXPECT_EQ(lines(bad.err), 1u) << bad.err;
    EXPECT_TRUE(has(bad.err, "no Vulkan device name contains 'nosuchdevice'")) << bad.err;
}

TEST_F(cli_device_gpu, FloatOnLavapipeMatchesTheReference) {
    const KnownPoints k = knownPoints(70000, 0.0, 50.0, 32);
    for (const char* device : {"gpu", "llvmpipe"}) {
        const ToolRun r =
            runTool(withArgs(withArgs({"apply"}, kChain),
                             {"--device", device, "--precision", "float", "--verify", "--summary"}),
                    k.text);
        ASSERT_EQ(r.code, ExitCode::success) << r.err;
        EXPECT_EQ(lines(r.err), 1u) << r.err;  // the summary, no validation message
        EXPECT_TRUE(has(r.err, "vqm: summary: 70000 points, float precision, lavapipe: llvmpipe"))
            << r.err;
        EXPECT_TRUE(has(r.err, "million points/s")) << r.err;
        EXPECT_TRUE(has(r.err, "(pass)")) << r.err;
        expectWithin(k, r.out, [&](const Vec3<double>& p) {
            return helpBound(std::numeric_limits<float>::epsilon(), p) * 1.25;
        });
    }
    // The README example: known points.
    const ToolRun e = runTool({"apply", "--scale", "2,1,1", "--rotate", "0,0,1,90", "--translate",
                               "1,2,3", "--device", "gpu", "--precision", "float"},
                              "1 1 1\n0 0 0\n");
    ASSERT_EQ(e.code, ExitCode::success) << e.err;
    const auto p = parsePoints(e.out);
    ASSERT_EQ(p.size(), 2u);
    EXPECT_NEAR(p[0].x, 0.0, 1e-6);
    EXPECT_NEAR(p[0].y, 4.0, 1e-6);
    EXPECT_NEAR(p[0].z, 4.0, 1e-6);
    EXPECT_EQ(p[1], Vec3<double>(1, 2, 3));
}

// --form quaternion really runs the quaternion shader: the CLI's float output equals, bit for
// bit, vqm::gpu::run of a TransformPointsJob in the quaternion form run in process on the same
// device, passes --verify, and differs from the affine form (the default) somewhere in the last
// bits.
TEST_F(cli_device_gpu, FormQuaternionRunsTheQuaternionShader) {
    const KnownPoints k = knownPoints(4000, 0.0, 50.0, 32);
    const Args chain = {"--rotate", "1,2,3,37", "--scale", "1.5,0.5,2", "--translate", "0.25,-3,7"};
    const auto run = [&](const char* form) {
        return runTool(
            withArgs(withArgs({"apply"}, chain), {"--device", "gpu", "--precision", "float",
                                                  "--form", form, "--verify", "--summary"}),
            k.text);
    };
    const ToolRun q = run("quaternion"), a = run("affine");
    for (const ToolRun* r : {&q, &a}) {
        ASSERT_EQ(r->code, ExitCode::success) << r->err;
        EXPECT_EQ(lines(r->err), 1u) << r->err;  // the summary, no validation message
        EXPECT_TRUE(has(r->err, "(pass)")) << r->err;
    }
    EXPECT_NE(q.out, a.out) << "the two forms gave the same bits: was --form ignored?";

    // The same points through the job in process, quaternion form.
    auto options = parseApplyOptions(withArgs(chain, {"--precision", "float"}));
    ASSERT_TRUE(options);
    auto resolved = resolveForApply(options->chain, options->precision);
    ASSERT_TRUE(resolved);
    DeviceChoice gpuChoice;
    gpuChoice.by = DeviceChoice::By::gpu;
    auto plan = chooseDevice(gpuChoice, probeDevices());
    ASSERT_TRUE(plan) << plan.error().message;
    auto context = openVulkanContext(plan->index, nullptr);
    ASSERT_TRUE(context) << context.error().message;
    std::vector<float> in;  // read as vqm apply reads float input: straight to float
    for (const char* p = k.text.c_str(); *p != '\0';) {
        char* e = nullptr;
        const float f = std::strtof(p, &e);
        if (e == p) break;
        in.push_back(f);
        p = e;
    }
    std::vector<float> out(in.size());
    TransformPointsJob<float> job;
    job.transform = resolved->transformFloat;
    job.input = packed(std::span<const float>(in));
    job.output = packed(std::span<float>(out));
    ASSERT_TRUE(gpu::run(*context, job, {gpu::TransformForm::quaternion}));
    const auto cli = parsePoints(q.out);
    ASSERT_EQ(cli.size() * 3, out.size());
    std::size_t same = 0;
    for (std::size_t i = 0; i < cli.size(); ++i)
        for (int c = 0; c < 3; ++c)
            same += static_cast<float>(cli[i][c]) == out[3 * i + static_cast<std::size_t>(c)];
    EXPECT_EQ(same, out.size()) << "the CLI's --form quaternion differs from the quaternion job";
}

TEST_F(cli_device_gpu, DoubleOnLavapipeUsesTheLocalOrigin) {
    // Data far from the origin and small in extent: 1e6 +- 10. Plain float would be off by
    // about |r| 2^-24 = 0.06; the local origin keeps the error near 10 * 2^-24 = 6e-7.
    const KnownPoints k = knownPoints(70000, 1e6, 10.0, 33);
    const ToolRun r =
        runTool(withArgs(withArgs({"apply"}, kChain),
                         {"--device", "gpu", "--precision", "double", "--verify", "--summary"}),
                k.text);
    ASSERT_EQ(r.code, ExitCode::success) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_TRUE(has(r.err, "double precision, lavapipe: llvmpipe")) << r.err;
    EXPECT_TRUE(has(r.err, "(pass)")) << r.err;
    // Within float rounding of the extent (|r - o| <= 10 sqrt(3), ||M||_F = sqrt(5.25)), far
    // below float rounding of |r| (about 0.06 here).
    const double extentBound =
        16.0 * std::numeric_limits<float>::epsilon() * std::sqrt(5.25) * 10.0 * std::sqrt(3.0);
    EXPECT_LT(extentBound, 1e-4);
    expectWithin(k, r.out, [&](const Vec3<double>&) { return extentBound + 1e-9; });
    // The README example point and the origin (in their own batch: first two points).
    const ToolRun e = runTool({"apply", "--scale", "2,1,1", "--rotate", "0,0,1,90", "--translate",
                               "1,2,3", "--device", "gpu", "--verify"},
                              "1 1 1\n0 0 0\n");
    ASSERT_EQ(e.code, ExitCode::success) << e.err;
    const auto p = parsePoints(e.out);
    ASSERT_EQ(p.size(), 2u);
    EXPECT_NEAR(p[0].y, 4.0, 1e-6);
    EXPECT_NEAR(p[1].x, 1.0, 1e-6);
}

TEST_F(cli_device_gpu, ABadIndexOrNameFailsWithTheDeviceList) {
    for (const char* device : {"7", "nosuchdevice"}) {
        const ToolRun r = runTool({"apply", "--device", device}, "1 2 3\n");
        EXPECT_EQ(r.code, ExitCode::usage) << device;
        EXPECT_EQ(r.out, "");
        EXPECT_EQ(lines(r.err), 1u) << r.err;
        EXPECT_EQ(r.err.rfind("vqm: --device ", 0), 0u) << r.err;
        EXPECT_TRUE(has(r.err, "llvmpipe")) << r.err;  // the list of devices
    }
    EXPECT_TRUE(has(runTool({"apply", "--device", "7"}, "").err, "no Vulkan device has index 7"));
    // Index 0 exists.
    const ToolRun ok = runTool({"apply", "--device", "0", "--precision", "float"}, "1 2 3\n");
    EXPECT_EQ(ok.code, ExitCode::success) << ok.err;
    EXPECT_EQ(ok.out, "1 2 3\n");
}

TEST_F(cli_device_gpu, AutoOnThisMachinePicksWhatTheHelpSays) {
    const ToolRun r = runTool({"apply", "--summary", "--verify"}, "1 2 3\n");
    ASSERT_EQ(r.code, ExitCode::success) << r.err;
    if (realGpuPresent()) {
        EXPECT_TRUE(has(r.err, "; auto: Vulkan device [")) << r.err;
    } else {
        EXPECT_TRUE(has(r.err, "cpu native (")) << r.err;
        EXPECT_TRUE(has(r.err, "; auto: the CPU path; the only usable Vulkan device")) << r.err;
        EXPECT_TRUE(has(r.err, "llvmpipe")) << r.err;
    }
}

// No Vulkan driver (the loader finds no ICD): auto falls back to the CPU path and says so; gpu,
// an index and a name fail with a clear error; vqm devices says there are none.
TEST(cli_device_no_driver, AutoFallsBackAndGpuFails) {
    ScopedEnv a("VK_DRIVER_FILES", "/nonexistent/vqm_no_such_icd.json");
    ScopedEnv b("VK_ICD_FILENAMES", "/nonexistent/vqm_no_such_icd.json");
    const ToolRun r = runTool({"apply", "--summary"}, "1 2 3\n");
    ASSERT_EQ(r.code, ExitCode::success) << r.err;
    EXPECT_TRUE(has(r.err, "cpu native (")) << r.err;
    EXPECT_TRUE(has(r.err, "auto: the CPU path, no Vulkan device")) << r.err;
    for (const char* device : {"gpu", "0", "llvmpipe"}) {
        const ToolRun g = runTool({"apply", "--device", device}, "1 2 3\n");
        EXPECT_EQ(g.code, ExitCode::failure) << device;
        EXPECT_EQ(g.out, "");
        EXPECT_EQ(lines(g.err), 1u) << g.err;
        EXPECT_TRUE(has(g.err, "no Vulkan device found")) << g.err;
    }
    const ToolRun d = runTool({"devices"});
    EXPECT_EQ(d.code, ExitCode::success);
    EXPECT_TRUE(has(d.out, "Vulkan devices: none (no Vulkan device found")) << d.out;
    EXPECT_TRUE(has(d.out, "auto: the CPU path")) << d.out;
}

// No Vulkan loader at all (libvulkan.so.1 missing; simulated by pointing vqm at a file that does
// not exist): the tool still starts, auto falls back to the CPU path, and gpu fails clearly.
TEST(cli_device_no_loader, AutoFallsBackAndGpuFails) {
    ScopedEnv a("VQM_VULKAN_LOADER", "/nonexistent/libvulkan.so.1");
    const ToolRun r = runTool({"apply", "--summary"}, "1 2 3\n");
    ASSERT_EQ(r.code, ExitCode::success) << r.err;
    EXPECT_EQ(r.out, "1 2 3\n");
    EXPECT_TRUE(has(r.err, "cpu native (")) << r.err;
    const ToolRun g = runTool({"apply", "--device", "gpu"}, "1 2 3\n");
    EXPECT_EQ(g.code, ExitCode::failure);
    EXPECT_EQ(g.out, "");
    EXPECT_EQ(lines(g.err), 1u) << g.err;
    EXPECT_TRUE(has(g.err, "the Vulkan loader /nonexistent/libvulkan.so.1 could not be loaded"))
        << g.err;
    EXPECT_TRUE(has(g.err, "install libvulkan1")) << g.err;
    const ToolRun d = runTool({"devices"});
    EXPECT_EQ(d.code, ExitCode::success);
    EXPECT_TRUE(has(d.out, "could not be loaded")) << d.out;
}
#else
TEST(cli_device_no_vulkan_build, GpuIsAClearError) {
    const ToolRun g = runTool({"apply", "--device", "gpu"}, "1 2 3\n");
    EXPECT_EQ(g.code, ExitCode::failure);
    EXPECT_TRUE(has(g.err, "VQM_BUILD_GPU=OFF")) << g.err;
    const ToolRun a = runTool({"apply", "--summary"}, "1 2 3\n");
    EXPECT_EQ(a.code, ExitCode::success) << a.err;
    EXPECT_TRUE(has(a.err, "without Vulkan")) << a.err;
}
#endif

}  // namespace
}  // namespace vqm::cli
