// End to end: the built `vqm` binary run as a child process, stdin from a file, stdout and
// stderr to files (no pipes, so nothing can fill up and block), under a deadline after which the
// child is killed and the test fails.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "vqm_test_support.hpp"

#ifndef VQM_CLI_PATH
#error "VQM_CLI_PATH must name the vqm binary (tests/cli.cmake)"
#endif

extern char** environ;

namespace {

namespace fs = std::filesystem;

struct ToolRun {
    int code = -1;  // exit status; -1 when killed or not started
    std::string out, err;
};

std::string slurp(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

class cli_binary : public ::testing::Test {
  protected:
    void SetUp() override {
        std::string tmpl = (fs::temp_directory_path() / "vqm-cli-test-XXXXXX").string();
        ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    // Runs vqm with args, stdin from `input`; stdout to `stdoutPath` when given.
    ToolRun vqm(const std::vector<std::string>& args, const std::string& input,
                const char* stdoutPath = nullptr) {
        const fs::path in = dir_ / "stdin", out = dir_ / "stdout", err = dir_ / "stderr";
        std::ofstream(in, std::ios::binary) << input;
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addopen(&fa, 0, in.c_str(), O_RDONLY, 0);
        posix_spawn_file_actions_addopen(&fa, 1, stdoutPath ? stdoutPath : out.c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0600);
        posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
        std::vector<char*> argv{const_cast<char*>(VQM_CLI_PATH)};
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        pid_t pid = 0;
        const int rc = posix_spawn(&pid, VQM_CLI_PATH, &fa, nullptr, argv.data(), environ);
        posix_spawn_file_actions_destroy(&fa);
        ToolRun r;
        if (rc != 0) {
            ADD_FAILURE() << "cannot start " << VQM_CLI_PATH << ": " << std::strerror(rc);
            return r;
        }
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        int status = 0;
        while (true) {
            const pid_t w = ::waitpid(pid, &status, WNOHANG);
            if (w == pid) break;
            if (std::chrono::steady_clock::now() > deadline) {
                ::kill(pid, SIGKILL);
                ::waitpid(pid, &status, 0);
                ADD_FAILURE() << "vqm did not finish within 60 s";
                return r;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        if (WIFEXITED(status))
            r.code = WEXITSTATUS(status);
        else
            ADD_FAILURE() << "vqm ended by signal " << WTERMSIG(status);
        if (!stdoutPath) r.out = slurp(out);
        r.err = slurp(err);
        return r;
    }

    fs::path dir_;
};

std::vector<std::vector<double>> parseLines(const std::string& text) {
    std::vector<std::vector<double>> rows;
    std::istringstream s(text);
    for (std::string line; std::getline(s, line);) {
        std::vector<double> row;
        const char* p = line.data();
        const char* const end = p + line.size();
        while (p < end) {
            while (p < end && *p == ' ') ++p;
            if (p == end) break;
            double v = 0;
            const auto r = std::from_chars(p, end, v);
            if (r.ec != std::errc()) {
                ADD_FAILURE() << "not a number in output line '" << line << "'";
                break;
            }
            row.push_back(v);
            p = r.ptr;
        }
        rows.push_back(row);
    }
    return rows;
}

std::string pointsText(const std::vector<vqm::Vec3<double>>& points) {
    std::string s;
    char buf[96];
    for (const auto& p : points) {
        std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", p.x, p.y, p.z);
        s += buf;
    }
    return s;
}

std::vector<vqm::Vec3<double>> randomPoints(std::size_t n, std::uint64_t seed) {
    vqm::test::Random rng(seed);
    std::vector<vqm::Vec3<double>> p;
    for (std::size_t i = 0; i < n; ++i) p.push_back(rng.vec(-20.0, 20.0));
    return p;
}

void expectOneErrorLine(const ToolRun& r, const std::string& contains) {
    EXPECT_EQ(r.err.rfind("vqm: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(contains), std::string::npos) << r.err;
}

// The chain of the quick start with a shear matrix added, and the same chain as matrices.
const std::vector<std::string> kChain{
    "--scale",     "2,1,0.5", "--rotate", "0,0,1,30",
    "--translate", "10,0,0",  "--then",   "--rotate",
    "1,0,0,90",    "--then",  "--matrix", "1,0.5,0,1, 0,1,0.25,2, 0,0,1,3, 0,0,0,1"};
glm::dmat4 chainMatrix() {
    const glm::dmat4 a = glm::translate(glm::dmat4(1.0), {10, 0, 0}) *
                         glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::dvec3(0, 0, 1)) *
                         glm::scale(glm::dmat4(1.0), {2, 1, 0.5});
    const glm::dmat4 b = glm::rotate(glm::dmat4(1.0), glm::radians(90.0), glm::dvec3(1, 0, 0));
    const glm::dmat4 c =
        glm::transpose(glm::dmat4(1, 0.5, 0, 1, 0, 1, 0.25, 2, 0, 0, 1, 3, 0, 0, 0, 1));
    return c * b * a;
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

TEST_F(cli_binary, HelpAndVersionExitZero) {
    for (const auto& args :
         {std::vector<std::string>{"--help"}, std::vector<std::string>{"apply", "--help"}}) {
        const ToolRun r = vqm(args, "");
        EXPECT_EQ(r.code, 0);
        EXPECT_EQ(r.err, "");
        for (const char* text : {"--translate", "--rotate", "--quat", "--scale", "--matrix",
                                 "--then", "--invert", "--precision", "Example", "Exit status"})
            EXPECT_NE(r.out.find(text), std::string::npos) << text;
    }
    const ToolRun v = vqm({"--version"}, "");
    EXPECT_EQ(v.code, 0);
    EXPECT_EQ(v.out.rfind("vqm ", 0), 0u);
}

TEST_F(cli_binary, ChainMatchesTheMatrixOracle) {
    const auto points = randomPoints(200, 21);
    const glm::dmat4 m = chainMatrix();
    for (const char* precision : {"double", "float"}) {
        const ToolRun r =
            vqm(with(with({"apply"}, kChain), {"--precision", precision, "--device", "cpu"}),
                pointsText(points));
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_EQ(r.err, "");
        const auto rows = parseLines(r.out);
        ASSERT_EQ(rows.size(), points.size());
        // float: coordinates up to about 35 rounded to float on input (2e-6), then through a
        // chain whose matrix has norm about 3, then rounded again on output.
        const double tol = precision[0] == 'd' ? 1e-12 : 1e-5;
        for (std::size_t i = 0; i < points.size(); ++i) {
            ASSERT_EQ(rows[i].size(), 3u);
            const auto want = vqm::test::applyMatrix(m, points[i]);
            const vqm::Vec3<double> got(rows[i][0], rows[i][1], rows[i][2]);
            EXPECT_LE(vqm::test::maxRelErr(got, want), tol) << i << " " << precision;
        }
    }
}

TEST_F(cli_binary, KnownPointsOfTheReadmeExample) {
    const ToolRun r = vqm({"apply", "--scale", "2,1,1", "--rotate", "0,0,1,90", "--translate",
                           "1,2,3", "--device", "cpu"},
                          "1 1 1\n0 0 0\n");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto rows = parseLines(r.out);
    ASSERT_EQ(rows.size(), 2u);
    const std::vector<std::vector<double>> want{{0, 4, 4}, {1, 2, 3}};
    for (std::size_t i = 0; i < 2; ++i)
        for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(rows[i][k], want[i][k], 1e-15);
}

TEST_F(cli_binary, HelpExampleOutputIsWhatVqmPrints) {
    const ToolRun help = vqm({"apply", "--help"}, "");
    // On the CPU: auto would take a real GPU where there is one, which computes in float.
    const ToolRun r = vqm({"apply", "--scale", "2,1,1", "--rotate", "0,0,1,90", "--translate",
                           "1,2,3", "--device", "cpu"},
                          "1 1 1\n");
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_FALSE(r.out.empty());
    EXPECT_NE(help.out.find("--translate 1,2,3\n  " + r.out.substr(0, r.out.size() - 1) + " "),
              std::string::npos)
        << r.out;
}

TEST_F(cli_binary, InvertRoundTripsTheInput) {
    const auto points = randomPoints(300, 22);
    for (const char* precision : {"double", "float"}) {
        const std::vector<std::string> fwd =
            with(with({"apply"}, kChain), {"--precision", precision, "--device", "cpu"});
        const ToolRun a = vqm(fwd, pointsText(points));
        ASSERT_EQ(a.code, 0) << a.err;
        const ToolRun b = vqm(with(fwd, {"--invert"}), a.out);
        ASSERT_EQ(b.code, 0) << b.err;
        const auto rows = parseLines(b.out);
        ASSERT_EQ(rows.size(), points.size());
        const double tol = precision[0] == 'd' ? 1e-12 : 2e-5;
        for (std::size_t i = 0; i < points.size(); ++i) {
            const vqm::Vec3<double> got(rows[i][0], rows[i][1], rows[i][2]);
            EXPECT_LE(vqm::test::maxRelErr(got, points[i]), tol) << i << " " << precision;
        }
    }
}

TEST_F(cli_binary, DoublePrecisionGivesSeventeenDigits) {
    const ToolRun d =
        vqm({"apply", "--translate", "0.1,0,0", "--precision", "double"}, "0.2 0 1\n");
    ASSERT_EQ(d.code, 0) << d.err;
    EXPECT_EQ(d.out, "0.30000000000000004 0 1\n");
    // In float the same sum is the float nearest 0.3, whose shortest form is 0.3.
    const ToolRun f = vqm({"apply", "--translate", "0.1,0,0", "--precision", "float"}, "0.2 0 1\n");
    ASSERT_EQ(f.code, 0) << f.err;
    EXPECT_EQ(f.out, "0.3 0 1\n");
    // The default is double, and output read back is the same double.
    const ToolRun g = vqm({"apply", "--rotate", "1,2,3,40", "--device", "cpu"}, "1.5 -2.25 3\n");
    ASSERT_EQ(g.code, 0) << g.err;
    const auto rows = parseLines(g.out);
    ASSERT_EQ(rows.size(), 1u);
    const auto q = vqm::quatAxisAngle(vqm::Vec3<double>(1, 2, 3), glm::radians(40.0)).value();
    const vqm::Vec3<double> want = vqm::VQMd(vqm::Vec3<double>(0.0), q, vqm::Mat3<double>(1.0)) *
                                   vqm::Vec3<double>(1.5, -2.25, 3);
    EXPECT_NEAR(rows[0][0], want.x, 1e-15);
    EXPECT_NEAR(rows[0][1], want.y, 1e-15);
    EXPECT_NEAR(rows[0][2], want.z, 1e-15);
}

TEST_F(cli_binary, BadInputLinesExitOneNamingTheLine) {
    struct Case {
        std::string input, message, out;
    };
    const std::vector<Case> cases{
        {"1 2 3\n# comment\n\nabc 2 3\n", "vqm: line 4: 'abc' is not a number\n", "1 2 3\n"},
        {"1 2 3\n4 5\n", "vqm: line 2: expected 3 numbers (x y z), found 2\n", "1 2 3\n"},
        {"1 2 3 4\n", "vqm: line 1: expected 3 numbers (x y z), found 4\n", ""},
        {"1, 2, 3\n", "vqm: line 1: '1,' is not a number (separate x y z by spaces, not commas)\n",
         ""},
    };
    for (const Case& c : cases) {
        const ToolRun r = vqm({"apply"}, c.input);
        EXPECT_EQ(r.code, 1) << c.input;
        EXPECT_EQ(r.err, c.message);
        EXPECT_EQ(r.out, c.out);
    }
}

TEST_F(cli_binary, BadOptionsExitTwo) {
    const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
        {{}, "no command"},
        {{"transmogrify"}, "unknown command 'transmogrify'"},
        {{"apply", "--translat", "1,2,3"}, "unknown option '--translat'"},
        {{"apply", "--translate"}, "--translate needs a value"},
        {{"apply", "--translate", "1,2"}, "expected three numbers"},
        {{"apply", "--scale", "2", "--scale", "3"}, "already has a scale"},
        {{"apply", "--rotate", "0,0,1,9", "--quat", "1,0,0,0"}, "already has a rotation"},
        {{"apply", "--scale", "2", "--then"}, "--then must be followed"},
        {{"apply", "--precision", "half"}, "not float or double"},
        {{"apply", "in.xyz"}, "unexpected argument 'in.xyz'"},
        {{"apply", "--matrix", "1", "2"}, "expected 16 numbers"},
        {{"apply", "--rotate=0,0,0,90"}, "axis is zero"},
    };
    for (const auto& [args, message] : cases) {
        const ToolRun r = vqm(args, "1 2 3\n");
        EXPECT_EQ(r.code, 2) << message;
        EXPECT_EQ(r.out, "");
        expectOneErrorLine(r, message);
    }
}

TEST_F(cli_binary, ZeroQuaternionIsBadUsage) {
    const ToolRun r = vqm({"apply", "--quat", "0,0,0,0"}, "1 2 3\n");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out, "");
    expectOneErrorLine(r, "quaternion is zero");
}

TEST_F(cli_binary, SingularScaleWorksForwardButNotInverted) {
    const ToolRun a = vqm({"apply", "--scale", "1,0,2", "--translate", "0,5,0"}, "1 2 3\n");
    EXPECT_EQ(a.code, 0) << a.err;
    EXPECT_EQ(a.out, "1 5 6\n");
    const ToolRun b = vqm({"apply", "--scale", "1,0,2", "--invert"}, "1 2 3\n");
    EXPECT_EQ(b.code, 1);
    EXPECT_EQ(b.out, "");
    expectOneErrorLine(b, "singular");
}

TEST_F(cli_binary, WriteFailureExitsOne) {
    if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
    for (const auto& args :
         {std::vector<std::string>{"apply"}, std::vector<std::string>{"--help"}}) {
        const ToolRun r = vqm(args, "1 2 3\n", "/dev/full");
        EXPECT_EQ(r.code, 1) << args[0];
        expectOneErrorLine(r, "standard output: write failed: No space left on device");
    }
}

TEST_F(cli_binary, StreamsManyPointsAcrossBatches) {
    // 150,001 points: more than two 65,536-point batches and several 1 MiB read blocks.
    const std::size_t n = 150001;
    std::string input;
    input.reserve(n * 24);
    char buf[64];
    for (std::size_t i = 0; i < n; ++i) {
        input.append(buf, static_cast<std::size_t>(
                              std::snprintf(buf, sizeof buf, "%zu %zu -%zu\n", i, i % 7, i)));
    }
    const ToolRun r =
        vqm({"apply", "--translate", "0.5,0,0", "--summary", "--device", "cpu"}, input);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(static_cast<std::size_t>(std::count(r.out.begin(), r.out.end(), '\n')), n);
    EXPECT_EQ(r.out.substr(0, 16), "0.5 0 0\n1.5 1 -1");  // -0 + 0 is +0
    EXPECT_NE(r.out.find("\n150000.5 4 -150000\n"), std::string::npos);
    expectOneErrorLine(r, "summary: 150001 points, double precision, cpu native (");
}

TEST_F(cli_binary, EmptyInputAndComments) {
    const ToolRun e = vqm({"apply", "--scale", "2"}, "");
    EXPECT_EQ(e.code, 0);
    EXPECT_EQ(e.out, "");
    EXPECT_EQ(e.err, "");
    const ToolRun c = vqm({"apply", "--scale", "2"}, "# x y z\r\n\r\n1 2 3\r\n  # more\n4 5 6");
    EXPECT_EQ(c.code, 0) << c.err;
    EXPECT_EQ(c.out, "2 4 6\n8 10 12\n");
}

// --device end to end: the binary on lavapipe with the validation layer on (VQM_VALIDATION=1 in
// its environment; any message fails it), `vqm devices`, and a device index that does not exist.
#if VQM_TEST_GPU
TEST_F(cli_binary, DeviceGpuOnLavapipeWithValidation) {
    ::setenv("VQM_VALIDATION", "1", 1);
    const auto points = randomPoints(1000, 23);
    const ToolRun f = vqm(with(with({"apply"}, kChain), {"--device", "gpu", "--precision", "float",
                                                         "--verify", "--summary"}),
                          pointsText(points));
    const ToolRun d =
        vqm(with(with({"apply"}, kChain), {"--device", "gpu", "--verify", "--summary"}),
            pointsText(points));
    ::unsetenv("VQM_VALIDATION");
    for (const ToolRun* r : {&f, &d}) {
        ASSERT_EQ(r->code, 0) << r->err;
        expectOneErrorLine(*r, ", lavapipe: llvmpipe");
        EXPECT_NE(r->err.find("(pass)"), std::string::npos) << r->err;
        EXPECT_EQ(std::count(r->out.begin(), r->out.end(), '\n'), 1000);
    }
    const glm::dmat4 m = chainMatrix();
    const auto rows = parseLines(d.out);
    ASSERT_EQ(rows.size(), points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto want = vqm::test::applyMatrix(m, points[i]);
        // |r - o| up to 35 from the batch's centre, ||M||_F about 2.3: 16 * 2^-23 * 80.
        for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(rows[i][k], want[int(k)], 2e-4) << i;
    }
}

TEST_F(cli_binary, DevicesListsLavapipe) {
    const ToolRun r = vqm({"devices"}, "");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("llvmpipe"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\nauto: "), std::string::npos) << r.out;
}

TEST_F(cli_binary, AMissingDeviceIndexExitsTwo) {
    const ToolRun r = vqm({"apply", "--device", "42"}, "1 2 3\n");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out, "");
    expectOneErrorLine(r, "--device 42: no Vulkan device has index 42; ");
    EXPECT_NE(r.err.find("llvmpipe"), std::string::npos) << r.err;
}
#endif

}  // namespace
