// Golden tests of the vqm command line: every help text, --version, deterministic runs (apply on
// the CPU paths, transform of small files, pose JSON and skin PLY/OBJ on the CPU) and the exact
// standard error and exit code of bad usages, each compared byte for byte with a file under
// tests/golden/. They pin the CLI's outputs so that a refactor of the command table, the parser
// or the commands cannot change what users' scripts see.
//
// Each case runs `vqm ARGS` in process (runVqm, as test_cli does), with ARGS' placeholders
// @DATA@ (tests/data) and @OUT@ (a private temporary directory) replaced, and renders
//   exit N
//   --- stdout (B bytes)
//   <stdout>
//   --- stderr (B bytes)
//   <stderr>
// which must equal tests/golden/<case>.txt. Files the run writes (OUT paths listed by the case)
// must equal tests/golden/<case>.<name>.
//
// Normalisation (documented, applied to stdout and stderr before the comparison): the two
// directories are written back as @DATA@ and @OUT@; in the one-line summaries of `vqm apply
// --summary` and `vqm transform` (without --quiet) every duration "<number> s" becomes "<t> s",
// every rate "<number> million points/s" becomes "<r> million points/s", and the native engine's
// "cpu native (ISA), N threads" becomes "cpu native (<isa>), <n> threads". In output files
// only the two directories are written back (a skinned PLY's comment names its model), so that
// the golden files hold no path of the machine that wrote them. Nothing else is rewritten. The runs
// use --device cpu (the native path) or the CPU reference engine, with transforms whose arithmetic
// is exact (scales by powers of two, integer translations, half turns) or, for inexact ones, the
// scalar CPU reference only, so that the golden bytes do not depend on the machine's vector width.
//
// Regenerating on purpose: VQM_GOLDEN_UPDATE=1 ctest -R cli_golden (or the test binary) writes
// the rendered outputs into tests/golden/ and FAILS every case it rewrote, so that an update is
// never silent; review `git diff tests/golden` and run again without the variable.
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm_cli_test_support.hpp"
#include "vqm_file_test_support.hpp"

namespace {

const std::string kData = std::string(VQM_SOURCE_DIR) + "/tests/data";
const std::string kGolden = std::string(VQM_SOURCE_DIR) + "/tests/golden";

const std::string& outDir() {
    return vqm::test::tempDir("vqm_cli_golden");
}

std::string replaceAll(std::string s, const std::string& from, const std::string& to) {
    if (from.empty()) return s;
    for (std::size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size())
        s.replace(p, from.size(), to);
    return s;
}

std::string expand(const std::string& arg) {
    return replaceAll(replaceAll(arg, "@DATA@", kData), "@OUT@", outDir());
}

// The two directories written back as @OUT@ and @DATA@ (see the header comment).
std::string withoutPaths(const std::string& s) {
    return replaceAll(replaceAll(s, outDir(), "@OUT@"), kData, "@DATA@");
}

// The documented normalisation (see the header comment).
std::string normalise(std::string s) {
    s = withoutPaths(s);
    static const std::regex seconds(R"([0-9][0-9.e+-]* s\b)");
    static const std::regex rate(R"([0-9][0-9.e+-]* million points/s)");
    static const std::regex native(R"(cpu native \([^)]*\), [0-9]+ threads?)");
    s = std::regex_replace(s, rate, "<r> million points/s");
    s = std::regex_replace(s, seconds, "<t> s");
    s = std::regex_replace(s, native, "cpu native (<isa>), <n> threads");
    return s;
}

struct Case {
    std::string name;
    std::vector<std::string> args;
    std::string input;               // standard input
    std::vector<std::string> files;  // output files under @OUT@ compared with <name>.<file>
};

std::string render(const vqm::test::ToolRun& r) {
    const std::string out = normalise(r.out), err = normalise(r.err);
    return "exit " + std::to_string(static_cast<int>(r.code)) + "\n--- stdout (" +
           std::to_string(out.size()) + " bytes)\n" + out + "\n--- stderr (" +
           std::to_string(err.size()) + " bytes)\n" + err + "\n";
}

bool updating() {
    const char* v = std::getenv("VQM_GOLDEN_UPDATE");
    return v != nullptr && std::string(v) == "1";
}

// Compares `actual` with the golden file; under VQM_GOLDEN_UPDATE=1 rewrites it and fails.
void expectGolden(const std::string& file, const std::string& actual) {
    const std::string path = kGolden + "/" + file;
    struct stat st {};
    const bool present = ::stat(path.c_str(), &st) == 0;
    const std::string expected = present ? vqm::test::readBytes(path) : std::string();
    if (updating()) {
        if (present && expected == actual) return;
        vqm::test::writeBytes(path, actual);
        ADD_FAILURE() << "VQM_GOLDEN_UPDATE=1: rewrote " << path
                      << " (review git diff tests/golden, then run again without it)";
        return;
    }
    ASSERT_TRUE(present) << path << " is missing (VQM_GOLDEN_UPDATE=1 writes it on purpose)";
    EXPECT_TRUE(expected == actual) << "differs from " << path << "\n--- expected\n"
                                    << expected << "\n--- actual\n"
                                    << actual;
}

const char* const kCommands[] = {"apply", "transform", "devices", "bench",
                                 "pose",  "skin",      "render"};

std::vector<Case> helpCases() {
    std::vector<Case> cases = {
        {"help_top", {"--help"}, {}, {}},   {"help_top_short", {"-h"}, {}, {}},
        {"help_word", {"help"}, {}, {}},    {"help_unknown_topic", {"help", "nosuch"}, {}, {}},
        {"version", {"--version"}, {}, {}},
    };
    for (const char* c : kCommands) {
        cases.push_back({std::string("help_") + c, {"help", c}, {}, {}});
        cases.push_back({std::string(c) + "_help", {c, "--help"}, {}, {}});
        cases.push_back({std::string(c) + "_h", {c, "-h"}, {}, {}});
    }
    return cases;
}

const std::string kPoints = "1 2 3\n-4.5 0.25 1e3\n# a comment\n\n7 8 9\r\n0 0 0\n";

// vqm transform IN @OUT@/OUT --device cpu ARGS... --quiet, whose OUT is compared too.
Case fileCase(std::string name, std::string in, std::string out, std::vector<std::string> args) {
    std::vector<std::string> all = {"transform", std::move(in), "@OUT@/" + out, "--device", "cpu"};
    all.insert(all.end(), args.begin(), args.end());
    all.push_back("--quiet");
    return {std::move(name), std::move(all), {}, {std::move(out)}};
}

std::vector<Case> runCases() {
    return {
        {"apply_double",
         {"apply", "--device", "cpu", "--scale", "2", "--translate", "1,2,3"},
         kPoints,
         {}},
        {"apply_float",
         {"apply", "--device=cpu", "--precision", "float", "--scale=0.5,2,4", "--translate",
          "-1,0.5,3"},
         kPoints,
         {}},
        {"apply_chain_invert",
         {"apply", "--device", "cpu", "--quat", "0,0,0,1", "--then", "--scale", "2", "--invert"},
         kPoints,
         {}},
        {"apply_matrix",
         {"apply", "--device", "cpu", "--matrix", "2", "0", "0", "1", "0", "2",
          "0",     "2",        "0",   "0",        "2", "3", "0", "0", "0", "1"},
         kPoints,
         {}},
        {"apply_summary_verify",
         {"apply", "--device", "cpu", "--scale", "2", "--verify", "--summary"},
         kPoints,
         {}},
        {"apply_identity", {"apply", "--device", "cpu"}, kPoints, {}},
        {"apply_form_quaternion_cpu",
         {"apply", "--device", "cpu", "--form", "quaternion", "--scale", "2", "--translate",
          "1,2,3"},
         kPoints,
         {}},
        {"apply_bad_line", {"apply", "--device", "cpu"}, "1 2 3\n4 5\n6 7 8\n", {}},
        {"apply_help_first", {"apply", "--help", "--frob"}, {}, {}},
        fileCase("transform_ply_shard", "@DATA@/bun_zipper.ply", "shard.ply",
                 {"--scale", "2", "--translate", "1,2,3", "--points", "10:20"}),
        fileCase("transform_ply_to_xyz", "@DATA@/bun_zipper.ply", "bunny.xyz",
                 {"--scale", "4", "--points", "0:25"}),
        fileCase("transform_xyz_to_f32", "@OUT@/plain.xyz", "plain.f32", {"--translate", "1,1,1"}),
        fileCase("transform_xyz_to_f64", "@OUT@/plain.xyz", "plain.f64", {"--quat", "0,0,0,1"}),
        fileCase("transform_f32_to_xyz", "@OUT@/raw.f32", "raw32.xyz", {"--scale", "2"}),
        fileCase("transform_f64_to_ply", "@OUT@/raw.f64", "raw64.ply",
                 {"--scale", "0.25", "--translate", "-1,0,1"}),
        fileCase("transform_f32_in_format", "@OUT@/raw.f32", "raw.f32.out",
                 {"--in-format", "f32", "--out-format=f32", "--translate", "0.5,0.5,0.5"}),
        fileCase("transform_ply_big_endian", "@DATA@/bun_zipper.ply", "be.ply",
                 {"--scale", "0.5", "--points", "5:10", "--out-format", "ply-binary-be"}),
        fileCase("transform_xyz_text", "@OUT@/input.xyz", "text.xyz", {"--scale", "2"}),
        {"transform_las",
         {"transform", "@DATA@/simple.las", "@OUT@/moved.las", "--device", "cpu", "--translate",
          "100000000,0,0"},
         {},
         {"moved.las"}},
        fileCase("transform_las_quiet", "@DATA@/simple.las", "same.las", {"--scale", "2"}),
        fileCase("transform_pcd", "@DATA@/bunny.pcd", "bunny.pcd",
                 {"--scale", "2", "--translate", "0,1,0"}),
        fileCase("transform_pcd_binary", "@DATA@/bunny.pcd", "bunny_bin.pcd",
                 {"--out-format", "pcd-binary", "--quat", "0,1,0,0"}),
        {"transform_summary",
         {"transform", "@DATA@/bunny.pcd", "@OUT@/summary.pcd", "--device", "cpu", "--verify",
          "--scale", "2"},
         {},
         {}},
        {"pose_json",
         {"pose", "@DATA@/RiggedSimple.glb", "--device", "cpu", "--time", "0.5"},
         {},
         {}},
        {"pose_json_loop",
         {"pose", "@DATA@/CesiumMan.glb", "--device=cpu", "--time", "3.5", "--loop", "--loop"},
         {},
         {}},
        {"pose_rest", {"pose", "@DATA@/Fox.glb", "--device", "cpu", "--animation", "rest"}, {}, {}},
        {"skin_ply",
         {"skin", "@DATA@/RiggedSimple.glb", "@OUT@/skinned.ply", "--device", "cpu", "--time",
          "0.25"},
         {},
         {"skinned.ply"}},
        {"skin_obj",
         {"skin", "@DATA@/RiggedFigure.glb", "@OUT@/skinned.obj", "--device", "cpu", "--time",
          "0.5"},
         {},
         {"skinned.obj"}},
    };
}

std::vector<Case> usageCases() {
    std::vector<std::pair<std::string, std::vector<std::string>>> u = {
        {"no_command", {}},
        {"unknown_command", {"frobnicate"}},
        {"unknown_top_option", {"--frob"}},
        {"apply_unknown_option", {"apply", "--frob"}},
        {"apply_unknown_then_help", {"apply", "--frob", "--help"}},
        {"apply_positional", {"apply", "extra"}},
        {"apply_precision_missing", {"apply", "--precision"}},
        {"apply_precision_bad", {"apply", "--precision", "half"}},
        {"apply_precision_twice", {"apply", "--precision", "float", "--precision=double"}},
        {"apply_summary_value", {"apply", "--summary=yes"}},
        {"apply_verify_twice", {"apply", "--verify", "--verify"}},
        {"apply_translate_two", {"apply", "--translate", "1,2"}},
        {"apply_translate_missing", {"apply", "--translate"}},
        {"apply_translate_option", {"apply", "--translate", "--scale"}},
        {"apply_translate_nan", {"apply", "--translate", "1,x,3"}},
        {"apply_translate_comma", {"apply", "--translate", "1,2,"}},
        {"apply_translate_twice", {"apply", "--translate", "1,2,3", "--translate", "1,1,1"}},
        {"apply_quat_zero", {"apply", "--quat", "0,0,0,0"}},
        {"apply_rotate_zero_axis", {"apply", "--rotate", "0,0,0,90"}},
        {"apply_rotate_and_quat", {"apply", "--rotate", "0,0,1,90", "--quat", "1,0,0,0"}},
        {"apply_scale_two", {"apply", "--scale", "1,2"}},
        {"apply_then_first", {"apply", "--then", "--scale", "2"}},
        {"apply_then_last", {"apply", "--scale", "2", "--then"}},
        {"apply_then_twice", {"apply", "--scale", "2", "--then", "--then"}},
        {"apply_then_value", {"apply", "--then=1"}},
        {"apply_matrix_short", {"apply", "--matrix", "1", "2", "3"}},
        {"apply_matrix_with_scale",
         {"apply", "--scale", "2", "--matrix", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1"}},
        {"apply_matrix_not_affine", {"apply", "--matrix", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,1"}},
        {"apply_invert_twice", {"apply", "--invert", "--invert"}},
        {"apply_invert_singular", {"apply", "--device", "cpu", "--scale", "0", "--invert"}},
        {"apply_float_overflow",
         {"apply", "--device", "cpu", "--precision", "float", "--scale", "1e300"}},
        {"apply_device_missing", {"apply", "--device"}},
        {"apply_form_bad", {"apply", "--form", "matrix"}},
        {"apply_form_twice", {"apply", "--form", "affine", "--form=quaternion"}},
        {"apply_form_missing", {"apply", "--form"}},
        {"transform_form_bad", {"transform", "a", "b", "--form="}},
        {"apply_device_empty", {"apply", "--device="}},
        {"apply_device_twice", {"apply", "--device", "cpu", "--device", "gpu"}},
        {"transform_one_file", {"transform", "onlyone"}},
        {"transform_one_file_open_chain", {"transform", "a", "--scale", "2", "--then"}},
        {"transform_open_chain", {"transform", "a", "b", "--scale", "2", "--then"}},
        {"apply_open_chain_then_unknown", {"apply", "--scale", "2", "--then", "--frob"}},
        {"transform_no_files", {"transform"}},
        {"transform_unknown_option", {"transform", "a", "b", "--frob"}},
        {"transform_points_bad", {"transform", "a", "b", "--points", "3"}},
        {"transform_points_twice", {"transform", "a", "b", "--points", "0:1", "--points=1:2"}},
        {"transform_in_format_bad", {"transform", "a", "b", "--in-format", "foo"}},
        {"transform_out_format_twice",
         {"transform", "a", "b", "--out-format", "xyz", "--out-format", "ply"}},
        {"transform_precision_bad", {"transform", "a", "b", "--precision", "single"}},
        {"transform_quiet_value", {"transform", "a", "b", "--quiet=1"}},
        {"transform_verify_twice", {"transform", "a", "b", "--verify", "--verify"}},
        {"transform_missing_value", {"transform", "a", "b", "--out-format"}},
        {"transform_same_file", {"transform", "@OUT@/x.xyz", "@OUT@/x.xyz", "--device", "cpu"}},
        {"transform_missing_input",
         {"transform", "@OUT@/nosuch.xyz", "@OUT@/y.xyz", "--device", "cpu"}},
        {"transform_unknown_extension",
         {"transform", "@OUT@/in.abc", "@OUT@/y.xyz", "--device", "cpu"}},
        {"transform_help_late", {"transform", "a", "b", "--frob", "--help"}},
        {"transform_ply_to_f32_loses_data",
         {"transform", "@DATA@/bun_zipper.ply", "@OUT@/bunny.f32", "--device", "cpu", "--quiet"}},
        {"devices_positional", {"devices", "extra"}},
        {"devices_device_bad", {"devices", "--device="}},
        {"devices_device_twice", {"devices", "--device", "cpu", "--device", "cpu"}},
        {"bench_size_zero", {"bench", "--size", "0"}},
        {"bench_size_text", {"bench", "--size=abc"}},
        {"bench_repetitions_big", {"bench", "--repetitions", "100001"}},
        {"bench_size_twice", {"bench", "--size", "1", "--size", "2"}},
        {"bench_unknown", {"bench", "--frob"}},
        {"bench_unknown_then_help", {"bench", "--frob", "--help"}},
        {"bench_help_then_unknown", {"bench", "--help", "--frob"}},
        {"bench_missing_value", {"bench", "--json"}},
        {"bench_json_empty", {"bench", "--json="}},
        {"bench_device_bad", {"bench", "--device", ""}},
        {"pose_no_model", {"pose"}},
        {"pose_two_models", {"pose", "a.glb", "b.glb"}},
        {"pose_time_bad", {"pose", "a.glb", "--time", "soon"}},
        {"pose_time_twice", {"pose", "a.glb", "--time", "1", "--time", "2"}},
        {"pose_skin_bad", {"pose", "a.glb", "--skin", "-1"}},
        {"pose_loop_value", {"pose", "a.glb", "--loop=1"}},
        {"pose_instances", {"pose", "a.glb", "--instances", "2"}},
        {"pose_unknown_animation",
         {"pose", "@DATA@/RiggedSimple.glb", "--device", "cpu", "--animation", "nosuch"}},
        {"pose_missing_model", {"pose", "@OUT@/nosuch.glb", "--device", "cpu"}},
        {"skin_no_out", {"skin", "a.glb"}},
        {"skin_bad_extension", {"skin", "a.glb", "out.stl"}},
        {"skin_instances_zero", {"skin", "a.glb", "--instances", "0"}},
        {"skin_instances_with_out", {"skin", "a.glb", "out.ply", "--instances", "2"}},
        {"skin_time_step_alone", {"skin", "a.glb", "out.ply", "--time-step", "0.1"}},
        {"skin_skin_option", {"skin", "a.glb", "out.ply", "--skin", "0"}},
        {"skin_animation_twice",
         {"skin", "a.glb", "out.ply", "--animation", "0", "--animation", "1"}},
        {"render_no_out", {"render", "a.glb"}},
        {"render_bad_extension", {"render", "a.glb", "out.ply"}},
        {"render_size_bad", {"render", "a.glb", "out.png", "--size", "0x5"}},
        {"render_size_text", {"render", "a.glb", "out.png", "--size", "big"}},
        {"render_view_bad", {"render", "a.glb", "out.png", "--view", "1,2,3"}},
        {"render_view_degenerate", {"render", "a.glb", "out.png", "--view", "0,0,0,0,0,0"}},
        {"render_fov_bad", {"render", "a.glb", "out.png", "--fov", "180"}},
        {"render_instances_zero", {"render", "a.glb", "out.png", "--instances", "0"}},
        {"render_frames_zero", {"render", "a.glb", "out.png", "--frames", "0"}},
        {"render_device_cpu", {"render", "a.glb", "out.png", "--device", "cpu"}},
        {"render_skin_option", {"render", "a.glb", "out.png", "--skin", "0"}},
        {"render_time_twice", {"render", "a.glb", "out.png", "--time", "1", "--time", "2"}},
        {"render_unknown_animation",
         {"render", "@DATA@/RiggedSimple.glb", "@OUT@/never.png", "--animation", "nosuch"}},
        {"render_missing_model", {"render", "@OUT@/nosuch.glb", "@OUT@/never.png"}},
    };
    std::vector<Case> cases;
    for (auto& [name, args] : u) cases.push_back({"usage_" + name, args, {}, {}});
    return cases;
}

std::vector<Case> allCases() {
    std::vector<Case> all = helpCases();
    for (auto& c : runCases()) all.push_back(c);
    for (auto& c : usageCases()) all.push_back(c);
    return all;
}

class Golden : public ::testing::TestWithParam<Case> {
  protected:
    static void SetUpTestSuite() {
        // The inputs of the text and raw cases.
        vqm::test::writeBytes(outDir() + "/input.xyz",
                              "# x y z extra\n1 2 3 a\n-0.5 0.25 8 b\n\n1e10 -3 4.5 c\n");
        vqm::test::writeBytes(outDir() + "/plain.xyz", "1 2 3\n-0.5 0.25 8\n1e10 -3 4.5\n");
        const float f[] = {1.0f, -2.5f, 3.25f, 0.1f, 1e-3f, -7e5f};
        const double d[] = {1.0, -2.5, 3.25, 0.1, 1e-3, -7e5, 1e300, -1e-300, 42.0};
        vqm::test::writeBytes(outDir() + "/raw.f32",
                              std::string(reinterpret_cast<const char*>(f), sizeof f));
        vqm::test::writeBytes(outDir() + "/raw.f64",
                              std::string(reinterpret_cast<const char*>(d), sizeof d));
    }
};

TEST_P(Golden, MatchesTheGoldenFiles) {
    const Case& c = GetParam();
    std::vector<std::string> expanded;
    for (const auto& a : c.args) expanded.push_back(expand(a));
    const std::vector<std::string_view> args(expanded.begin(), expanded.end());
    for (const auto& f : c.files) ::remove((outDir() + "/" + f).c_str());
    const vqm::test::ToolRun r = vqm::test::runTool(args, c.input);
    expectGolden(c.name + ".txt", render(r));
    for (const auto& f : c.files) {
        const std::string path = outDir() + "/" + f;
        struct stat st {};
        ASSERT_EQ(::stat(path.c_str(), &st), 0) << "the run wrote no " << path;
        expectGolden(c.name + "." + f, withoutPaths(vqm::test::readBytes(path)));
    }
}

INSTANTIATE_TEST_SUITE_P(cli_golden, Golden, ::testing::ValuesIn(allCases()),
                         [](const ::testing::TestParamInfo<Case>& p) { return p.param.name; });

// The CPU reference engine (scalar, the same on every machine), in process: inexact transforms
// in both precisions, whose every last bit is pinned.
struct ReferenceCase {
    std::string name;
    std::vector<std::string> args;  // after "apply"
};

class GoldenReference : public ::testing::TestWithParam<ReferenceCase> {};

TEST_P(GoldenReference, MatchesTheGoldenFiles) {
    using namespace vqm::cli;
    const ReferenceCase& c = GetParam();
    const std::vector<std::string_view> args(c.args.begin(), c.args.end());
    auto options = parseApplyOptions(args);
    ASSERT_TRUE(options) << options.error().message;
    auto chain = resolveForApply(options->chain, options->precision);
    ASSERT_TRUE(chain) << chain.error().message;
    auto engine = makeCpuReferenceEngine();
    vqm::test::TempFile in(kPoints + "123456.789 -0.001 42\n1e-8 3.25 -7\n"), out, err;
    const ExitCode code =
        runApply(*options, *chain, *engine, StreamFds{in.fd(), out.fd(), err.fd()});
    expectGolden(c.name + ".txt", render({code, out.contents(), err.contents()}));
}

INSTANTIATE_TEST_SUITE_P(
    cli_golden, GoldenReference,
    ::testing::Values(
        ReferenceCase{
            "reference_double",
            {"--rotate", "0,0,1,30", "--then", "--scale", "1.5,2,3", "--translate", "0.1,0.2,0.3"}},
        ReferenceCase{"reference_float",
                      {"--precision", "float", "--rotate", "1,1,0,45", "--translate", "1,2,3"}},
        ReferenceCase{"reference_help_example",
                      {"--scale", "2,1,1", "--rotate", "0,0,1,90", "--translate", "1,2,3"}},
        ReferenceCase{"reference_verify_summary",
                      {"--quat", "1,2,3,4", "--verify", "--summary", "--precision", "float"}}),
    [](const ::testing::TestParamInfo<ReferenceCase>& p) { return p.param.name; });

}  // namespace
