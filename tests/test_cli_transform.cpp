// `vqm transform` end to end on the built binary (a child process per run): the bunny and
// generated files against double-precision matrices on the CPU paths and on lavapipe, every
// format and encoding round trip, normals, the precision modes at 640,000 m within their stated
// bounds, every bad input (exit code, message, no output left, input unchanged), SIGTERM
// mid-stream, shards whose concatenation equals the whole run, and a file larger than 128 MiB
// through the GPU path with the child's peak resident memory against the 512 MiB bound.
// The GPU cases (VQM_TEST_GPU) fail, never skip, when there is no Vulkan device.
#include <dirent.h>
#include <fcntl.h>
#include <ftw.h>
#include <pty.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "vqm/io/pcd.hpp"
#include "vqm/io/point_file.hpp"
#include "vqm_file_test_support.hpp"
#include "vqm_las_test_support.hpp"
#include "vqm_pcd_test_support.hpp"
#include "vqm_point_io_test_support.hpp"

namespace {

using Args = std::vector<std::string>;

const std::string kBunny = std::string(VQM_SOURCE_DIR) + "/tests/data/bun_zipper.ply";

using vqm::test::readBytes;
using vqm::test::writeBytes;

const std::string& tempDir() {
    return vqm::test::tempDir("vqm_cli_transform");
}
std::string tmp(const std::string& name) {
    return tempDir() + "/" + name;
}

bool exists(const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0;
}
// Temporary outputs left in a directory (".NAME.vqm-XXXXXX").
int leftovers(const std::string& dir) {
    int n = 0;
    if (DIR* d = ::opendir(dir.c_str())) {
        while (dirent* e = ::readdir(d))
            if (std::strstr(e->d_name, ".vqm-") != nullptr) ++n;
        ::closedir(d);
    }
    return n;
}

struct Child {
    int code = -1;  // exit status, or -signal
    std::string err;
    long maxRssKiB = 0;
};

struct ChildSetup {
    rlim_t fileSizeLimit = RLIM_INFINITY;  // RLIMIT_FSIZE, with SIGXFSZ ignored
    // SIGTERM once this file exists and holds at least killAtBytes bytes.
    std::string killWhenDirHasTemp;
    long killAtBytes = 0;
    int killSignal = SIGTERM;
};

Child run(const Args& args, const ChildSetup& setup = {}) {
    const std::string errPath = tmp("stderr.txt");
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int null = ::open("/dev/null", O_RDWR);
        ::dup2(null, 0);
        ::dup2(null, 1);
        ::dup2(err, 2);
        if (setup.fileSizeLimit != RLIM_INFINITY) {
            ::signal(SIGXFSZ, SIG_IGN);
            rlimit rl{setup.fileSizeLimit, setup.fileSizeLimit};
            ::setrlimit(RLIMIT_FSIZE, &rl);
        }
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(VQM_CLI_PATH));
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        ::execv(VQM_CLI_PATH, argv.data());
        ::_exit(127);
    }
    Child c;
    if (!setup.killWhenDirHasTemp.empty()) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
        bool killed = false;
        while (!killed && std::chrono::steady_clock::now() < deadline) {
            if (DIR* d = ::opendir(setup.killWhenDirHasTemp.c_str())) {
                while (dirent* e = ::readdir(d)) {
                    if (std::strstr(e->d_name, ".vqm-") == nullptr) continue;
                    struct stat st {};
                    const std::string p = setup.killWhenDirHasTemp + "/" + e->d_name;
                    if (::stat(p.c_str(), &st) == 0 && st.st_size >= setup.killAtBytes) {
                        ::kill(pid, setup.killSignal);
                        killed = true;
                        break;
                    }
                }
                ::closedir(d);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        EXPECT_TRUE(killed) << "the temporary output never reached " << setup.killAtBytes;
    }
    int status = 0;
    rusage ru{};
    ::wait4(pid, &status, 0, &ru);
    c.code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    c.maxRssKiB = ru.ru_maxrss;
    c.err = readBytes(errPath);
    return c;
}

int lines(const std::string& s) {
    return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
}

// Every point of a file, through vqm_io.
struct Loaded {
    vqm::io::PointLayout layout;
    std::vector<double> xyz, normals;
    std::vector<unsigned char> extra;
    std::vector<std::vector<unsigned char>> elements;
};
Loaded load(const std::string& path) {
    Loaded l;
    const int fd = ::open(path.c_str(), O_RDONLY);
    EXPECT_GE(fd, 0) << path;
    auto r = vqm::io::openPointReader(fd, path, *vqm::io::specFromPath(path));
    EXPECT_TRUE(r.ok()) << r.error().message;
    if (!r) return l;
    l.layout = (*r)->layout();
    l.elements.resize(l.layout.elements.size());
    for (std::size_t e = 0; e < std::max<std::size_t>(1, l.layout.elements.size()); ++e) {
        if (e == l.layout.vertexElement) {
            vqm::io::PointBatch b;
            do {
                EXPECT_TRUE((*r)->read(b, 65536).ok());
                l.xyz.insert(l.xyz.end(), b.xyz.begin(), b.xyz.end());
                l.normals.insert(l.normals.end(), b.normals.begin(), b.normals.end());
                l.extra.insert(l.extra.end(), b.extra.begin(), b.extra.end());
            } while (!b.end);
            continue;
        }
        std::size_t got = 0;
        do {
            EXPECT_TRUE((*r)->readRecords(e, l.elements[e], 10000, got).ok());
        } while (got != 0);
    }
    EXPECT_TRUE((*r)->finish().ok());
    ::close(fd);
    return l;
}

// The transform used throughout and its oracle, a double 4x4 built by GLM.
const Args kTransform{"--scale", "2,1,0.5", "--rotate", "1,2,3,40", "--translate", "10,-20,30"};
glm::dmat4 oracle() {
    return glm::translate(glm::dmat4(1.0), glm::dvec3(10, -20, 30)) *
           glm::rotate(glm::dmat4(1.0), glm::radians(40.0), glm::normalize(glm::dvec3(1, 2, 3))) *
           glm::scale(glm::dmat4(1.0), glm::dvec3(2, 1, 0.5));
}
constexpr double kNormM = 2.2912878474779199;  // ||diag(2,1,0.5)||_F
constexpr double kNormV = 30.0;

// The largest |got - M r| over all coordinates divided by the bound of the mode: eps * 16
// (|v| + ||M|| |r|) plus the rounding of the stored result (ulp/2 of its type).
double worstRatio(const std::vector<double>& in, const std::vector<double>& out,
                  const glm::dmat4& m, double eps, double storeEps) {
    EXPECT_EQ(in.size(), out.size());
    double worst = 0.0;
    for (std::size_t i = 0; i + 2 < in.size() && i + 2 < out.size(); i += 3) {
        const glm::dvec3 r(in[i], in[i + 1], in[i + 2]);
        const glm::dvec3 want = glm::dvec3(m * glm::dvec4(r, 1.0));
        for (int k = 0; k < 3; ++k) {
            const double bound =
                16 * eps * (kNormV + kNormM * glm::length(r)) + storeEps * std::abs(want[k]);
            worst = std::max(worst, std::abs(out[i + k] - want[k]) / bound);
        }
    }
    return worst;
}

// The summary's time split "(read R s, transform T s, write W s)": each stage's busy time is
// non-negative and within the command's wall time (the stages run on three threads inside it;
// slack for the 3 significant digits printed), so their sum is at most three times the wall
// time. Returns the sum.
double expectStageTimes(const std::string& err) {
    const std::size_t at = err.find(" NaN), ");
    EXPECT_NE(at, std::string::npos) << err;
    const std::size_t split = err.find(" precision (read ");
    EXPECT_NE(split, std::string::npos) << err;
    if (at == std::string::npos || split == std::string::npos) return -1.0;
    double wall = -1, read = -1, transform = -1, write = -1;
    EXPECT_EQ(std::sscanf(err.c_str() + at, " NaN), %lf s,", &wall), 1) << err;
    EXPECT_EQ(
        std::sscanf(err.c_str() + split, " precision (read %lf s, transform %lf s, write %lf s)",
                    &read, &transform, &write),
        3)
        << err;
    const double slack = 0.002 * wall + 0.001;
    for (const double t : {read, transform, write}) {
        EXPECT_GE(t, 0.0) << err;
        EXPECT_LE(t, wall + slack) << err;
    }
    const double sum = read + transform + write;
    EXPECT_LE(sum, 3 * (wall + slack)) << err;
    return sum;
}

std::string makeF32(std::size_t n, unsigned seed, float lo = -100.0f, float hi = 100.0f) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> d(lo, hi);
    std::string bytes(n * 12, '\0');
    auto* p = reinterpret_cast<float*>(bytes.data());
    for (std::size_t i = 0; i < 3 * n; ++i) p[i] = d(rng);
    return bytes;
}

// ---------------------------------------------------------------------------------------------

void bunnyAgainstMatrices(const std::string& device) {
    const std::string out = tmp("bunny_" + device + ".ply");
    Args args{"transform", kBunny, out, "--device", device, "--verify"};
    args.insert(args.end(), kTransform.begin(), kTransform.end());
    const Child c = run(args);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_EQ(lines(c.err), 1) << c.err;
    EXPECT_NE(c.err.find("vqm: transform: 35947 points (0 NaN)"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("million points/s"), std::string::npos);
    EXPECT_NE(c.err.find("float precision"), std::string::npos);
    EXPECT_NE(c.err.find("pass) over every point"), std::string::npos) << c.err;
    expectStageTimes(c.err);
    const Loaded in = load(kBunny), got = load(out);
    EXPECT_LE(worstRatio(in.xyz, got.xyz, oracle(), 0x1p-23, 0x1p-24), 1.0);
    // Every other property and the faces unchanged; the header too.
    EXPECT_EQ(got.extra, in.extra);
    EXPECT_EQ(got.elements, in.elements);
    EXPECT_EQ(got.layout.headerLines, in.layout.headerLines);
    EXPECT_EQ(got.layout.encoding, vqm::io::PlyEncoding::ascii);
}

TEST(cli_transform, BunnyOnTheNativeCpuPathAgainstDoubleMatrices) {
    bunnyAgainstMatrices("cpu");
}

#if VQM_TEST_GPU
TEST(cli_transform, BunnyOnLavapipeAgainstDoubleMatrices) {
    bunnyAgainstMatrices("gpu");
}
#endif

TEST(cli_transform, RoundTripsThroughEveryFormatAndEncoding) {
    // The bunny, untransformed, through every PLY encoding and back to ascii.
    std::string prev = kBunny;
    int i = 0;
    for (const char* f :
         {"ply-binary-be", "ply-binary", "ply-ascii", "ply-binary-be", "ply-ascii"}) {
        const std::string next = tmp("rt" + std::to_string(i++) + ".ply");
        const Child c =
            run({"transform", prev, next, "--out-format", f, "--device", "cpu", "--quiet"});
        ASSERT_EQ(c.code, 0) << f << c.err;
        EXPECT_EQ(c.err, "");
        prev = next;
    }
    const Loaded a = load(kBunny), b = load(prev);
    EXPECT_EQ(a.xyz, b.xyz);
    EXPECT_EQ(a.extra, b.extra);
    EXPECT_EQ(a.elements, b.elements);
    // Double x y z: f64 -> ply (double) -> xyz -> f64, bit for bit.
    std::string f64(24 * 1000, '\0');
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> d(-1e6, 1e6);
    for (std::size_t k = 0; k < 3000; ++k) {
        const double v = d(rng);
        std::memcpy(f64.data() + 8 * k, &v, 8);
    }
    writeBytes(tmp("d.f64"), f64);
    for (const auto& [from, to] :
         std::vector<std::pair<std::string, std::string>>{{"d.f64", "d.ply"},
                                                          {"d.ply", "d_be.ply"},
                                                          {"d_be.ply", "d.xyz"},
                                                          {"d.xyz", "d2.f64"}}) {
        Args args{"transform", tmp(from), tmp(to), "--device", "cpu", "--quiet"};
        if (to == "d_be.ply") args.insert(args.end(), {"--out-format", "ply-binary-be"});
        const Child c = run(args);
        ASSERT_EQ(c.code, 0) << from << " -> " << to << ": " << c.err;
    }
    EXPECT_NE(readBytes(tmp("d.ply")).find("property double x"), std::string::npos);
    EXPECT_NE(readBytes(tmp("d_be.ply")).find("binary_big_endian"), std::string::npos);
    EXPECT_EQ(readBytes(tmp("d2.f64")), f64);
}

TEST(cli_transform, NormalsByTheInverseTranspose) {
    // The plane x = y under M = diag(2,1,1) (MATH.md 3.10): n' = (1, -2, 0)/sqrt(5).
    writeBytes(tmp("n.ply"),
               "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
               "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
               "property uchar red\nend_header\n"
               "1 1 0 0.70710678 -0.70710678 0 200\n"
               "2 2 5 0.70710678 -0.70710678 0 100\n");
    const Child c = run({"transform", tmp("n.ply"), tmp("n_out.ply"), "--scale", "2,1,1",
                         "--device", "cpu", "--out-format", "ply-binary"});
    ASSERT_EQ(c.code, 0) << c.err;
    const Loaded got = load(tmp("n_out.ply"));
    ASSERT_EQ(got.normals.size(), 6u);
    EXPECT_NEAR(got.normals[0], 1 / std::sqrt(5.0), 1e-6);
    EXPECT_NEAR(got.normals[1], -2 / std::sqrt(5.0), 1e-6);
    EXPECT_NEAR(got.normals[2], 0.0, 1e-7);
    EXPECT_EQ(got.xyz[0], 2.0);
    EXPECT_EQ(got.xyz[3], 4.0);
    EXPECT_EQ(got.extra, (std::vector<unsigned char>{200, 100}));
}

TEST(cli_transform, NanPassesThroughAndIsCounted) {
    writeBytes(tmp("nan.xyz"), "1 2 3 a\nnan 0 0 b\n4 5 6 c\n");
    const Child c = run({"transform", tmp("nan.xyz"), tmp("nan_out.xyz"), "--translate", "1,1,1",
                         "--device", "cpu"});
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.err.find("3 points (1 NaN)"), std::string::npos) << c.err;
    // The affine kernel multiplies the whole row: one NaN makes the point NaN, as IEEE says.
    EXPECT_EQ(readBytes(tmp("nan_out.xyz")), "2 3 4 a\nnan nan nan b\n5 6 7 c\n");
}

// ---------------------------------------------------------------------------------------------
// Precision at 640,000 m (the coordinates of simple.las): a 100 m tile.

struct Tile {
    std::vector<double> xyz;
    std::string path;
};
const Tile& tile() {
    static const Tile tile = [] {
        Tile t;
        t.path = tmp("tile.f64");
        std::mt19937_64 rng(640000);
        std::uniform_real_distribution<double> d(0.0, 100.0);
        for (int i = 0; i < 200000; ++i) {
            t.xyz.push_back(640000.0 + d(rng));
            t.xyz.push_back(850000.0 + d(rng));
            t.xyz.push_back(400.0 + d(rng));
        }
        writeBytes(t.path,
                   std::string(reinterpret_cast<const char*>(t.xyz.data()), t.xyz.size() * 8));
        return t;
    }();
    return tile;
}
const Args kGeo{"--rotate", "0,0,1,30", "--translate", "100.5,-200.25,3"};
glm::dmat4 geoOracle() {
    return glm::translate(glm::dmat4(1.0), glm::dvec3(100.5, -200.25, 3)) *
           glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::dvec3(0, 0, 1));
}
std::vector<double> readF64(const std::string& path) {
    const std::string b = readBytes(path);
    std::vector<double> v(b.size() / 8);
    std::memcpy(v.data(), b.data(), v.size() * 8);
    return v;
}
double maxError(const std::vector<double>& in, const std::vector<double>& out,
                const glm::dmat4& m) {
    double worst = 0.0;
    for (std::size_t i = 0; i < in.size(); i += 3) {
        const glm::dvec3 want = glm::dvec3(m * glm::dvec4(in[i], in[i + 1], in[i + 2], 1.0));
        for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(out[i + k] - want[k]));
    }
    return worst;
}
double precisionRun(const std::string& precision, const std::string& device) {
    const std::string out = tmp("tile_" + precision + "_" + device + ".f64");
    Args args{"transform", tile().path, out,    "--precision",
              precision,   "--device",  device, "--verify"};
    args.insert(args.end(), kGeo.begin(), kGeo.end());
    const Child c = run(args);
    EXPECT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.err.find("pass) over every point"), std::string::npos) << c.err;
    const auto got = readF64(out);
    EXPECT_EQ(got.size(), tile().xyz.size());
    const double e = maxError(tile().xyz, got, geoOracle());
    std::printf("[ measured ] --precision %s --device %s at 640,000 m: largest error %.3g m\n",
                precision.c_str(), device.c_str(), e);
    return e;
}

// The bounds of the README (|v|_inf = 200.25, ||M||_F = sqrt(3), |r| < 1.1e6, |r - o| < 87 m).
const double kR = 1.1e6, kV = 200.25, kM = std::sqrt(3.0);
TEST(cli_transform, FloatPrecisionAt640kmIsWithinItsBound) {
    const double e = precisionRun("float", "cpu");
    EXPECT_LE(e, 16 * 0x1p-23 * (kV + kM * kR));
    EXPECT_GT(e, 1e-3);  // and why double exists: float misses by centimetres here
}
TEST(cli_transform, DoublePrecisionOnTheCpuAt640kmIsWithinItsBound) {
    const double e = precisionRun("double", "cpu");
    EXPECT_LE(e, 16 * 0x1p-52 * (kV + kM * kR));
    EXPECT_LT(e, 1e-8);
    // auto picks double for a double file.
    Args args{"transform", tile().path, tmp("auto.f64"), "--device", "cpu"};
    const Child c = run(args);
    EXPECT_NE(c.err.find("double precision"), std::string::npos) << c.err;
}
#if VQM_TEST_GPU
TEST(cli_transform, DoublePrecisionOnLavapipeAt640kmIsSubMillimetre) {
    const double e = precisionRun("double", "gpu");
    EXPECT_LE(e, 16 * 0x1p-23 * kM * 87.0 + 16 * 0x1p-52 * (kV + kM * kR));
    EXPECT_LT(e, 1e-3);
}
#endif

// ---------------------------------------------------------------------------------------------
// LAS and PCD: the real samples and generated files of every version, format and encoding.

const std::string kData = std::string(VQM_SOURCE_DIR) + "/tests/data/";
const std::string kSimpleLas = kData + "simple.las";

std::string checker(const char* script, const std::string& file) {
    return vqm::test::runChecker(kData + "validate/" + script, file);
}

TEST(cli_transform, LasIdentityIsBitForBit) {
    const Child c = run({"transform", kSimpleLas, tmp("simple_id.las"), "--device", "cpu"});
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.err.find("1065 points (0 NaN)"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("double precision"), std::string::npos) << c.err;
    EXPECT_EQ(c.err.find("LAS offset"), std::string::npos) << c.err;
    EXPECT_EQ(readBytes(tmp("simple_id.las")), readBytes(kSimpleLas));
    for (const auto& [minor, format] : vqm::test::lasVersionsAndFormats()) {
        vqm::test::LasSpec s;
        s.minor = minor;
        s.format = format;
        s.extraBytes = format % 3;
        s.points = 300;
        const std::string in = tmp("gen_id.las"), out = tmp("gen_id_out.las");
        const std::string bytes = vqm::test::makeLas(s);
        writeBytes(in, bytes);
        const Child g = run({"transform", in, out, "--device", "cpu"});
        ASSERT_EQ(g.code, 0) << g.err;
        EXPECT_EQ(g.err.find("coordinate system"), std::string::npos) << g.err;  // identity
        EXPECT_EQ(readBytes(out), bytes) << "LAS 1." << minor << " format " << format;
    }
}

// simple.las (near 640,000 m) under the test transform on `device`, against double matrices:
// within half the scale of 0.01 plus the engine's bound in double mode.
void simpleLasAgainstMatrices(const std::string& device) {
    const std::string out = tmp("simple_" + device + ".las");
    Args args{"transform", kSimpleLas, out, "--device", device, "--verify"};
    args.insert(args.end(), kTransform.begin(), kTransform.end());
    const Child c = run(args);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_EQ(lines(c.err), 1) << c.err;
    EXPECT_NE(c.err.find("1065 points (0 NaN)"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("double precision"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("pass) over every point"), std::string::npos) << c.err;
    const std::string in = readBytes(kSimpleLas);
    const auto f = vqm::test::parseLas(in);
    // The GPU's double mode transforms float offsets from the chunk's centre (the file's box).
    const glm::dvec3 centre(0.5 * (f.min[0] + f.max[0]), 0.5 * (f.min[1] + f.max[1]),
                            0.5 * (f.min[2] + f.max[2]));
    auto bound = [&](const glm::dvec3& r) {
        return 16 * 0x1p-52 * (kNormV + kNormM * glm::length(r)) +
               (device == "gpu" ? 16 * 0x1p-23 * kNormM * glm::length(r - centre) : 0.0);
    };
    vqm::test::expectLasTransformed(in, readBytes(out), oracle(), "simple.las on " + device, bound);
    const std::string check = checker("lascheck.py", out);
    EXPECT_NE(check.find("legacy_point_count=1065 by_return=(925, 114, 21, 5, 0)"),
              std::string::npos)
        << check;
    EXPECT_NE(check.find("decoded bbox matches header: True"), std::string::npos) << check;
}

TEST(cli_transform, LasNear640kmOnTheCpuAgainstDoubleMatrices) {
    simpleLasAgainstMatrices("cpu");
}
#if VQM_TEST_GPU
TEST(cli_transform, LasNear640kmOnLavapipeAgainstDoubleMatrices) {
    simpleLasAgainstMatrices("gpu");
}
#endif

TEST(cli_transform, LasEveryVersionAndFormatUnderATransform) {
    for (const auto& [minor, format] : vqm::test::lasVersionsAndFormats()) {
        vqm::test::LasSpec s;
        s.minor = minor;
        s.format = format;
        s.extraBytes = 2;
        s.seed = 99 + format;
        const std::string in = tmp("gen_t.las"), out = tmp("gen_t_out.las");
        const std::string bytes = vqm::test::makeLas(s);
        writeBytes(in, bytes);
        Args args{"transform", in, out, "--device", "cpu"};
        args.insert(args.end(), kTransform.begin(), kTransform.end());
        const Child c = run(args);
        ASSERT_EQ(c.code, 0) << c.err;
        // The GeoTIFF VLR is kept, and the summary says what that means.
        EXPECT_NE(c.err.find("the coordinate system record (GeoTIFF GeoKeyDirectory (34735)) is "
                             "kept as it was"),
                  std::string::npos)
            << c.err;
        vqm::test::expectLasTransformed(
            bytes, readBytes(out), oracle(),
            "LAS 1." + std::to_string(minor) + " format " + std::to_string(format));
    }
}

TEST(cli_transform, LasOffsetIsRechosenWhenTheTransformWouldOverflow) {
    const std::string out = tmp("simple_far.las");
    const Child c =
        run({"transform", kSimpleLas, out, "--device", "cpu", "--translate", "30000000,-5e7,0"});
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.err.find("; LAS offset changed to "), std::string::npos) << c.err;
    const glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(3e7, -5e7, 0));
    const std::string got = readBytes(out);
    vqm::test::expectLasTransformed(readBytes(kSimpleLas), got, m, "far");
    const auto f = vqm::test::parseLas(got);
    EXPECT_NE(f.offset[0], 0.0);
    EXPECT_NE(f.offset[1], 0.0);
    EXPECT_EQ(f.offset[2], 0.0);  // z fits: its offset is kept
    const std::string check = checker("lascheck.py", out);
    EXPECT_NE(check.find("decoded bbox matches header: True"), std::string::npos) << check;
}

// A PCD under the test transform: float precision, coordinates within the float bound, every
// other field unchanged, the header kept, the encoding IN's.
void pcdAgainstMatrices(const std::string& file, const std::string& device,
                        const std::string& summary, const std::string& data) {
    const std::string in = kData + file, out = tmp("pcd_" + device + "_" + file);
    Args args{"transform", in, out, "--device", device, "--verify"};
    args.insert(args.end(), kTransform.begin(), kTransform.end());
    const Child c = run(args);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.err.find(summary), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("float precision"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("pass) over every point"), std::string::npos) << c.err;
    const Loaded a = load(in), b = load(out);
    ASSERT_EQ(a.xyz.size(), b.xyz.size());
    std::vector<double> ax, bx;  // the finite points; NaN stays NaN
    for (std::size_t i = 0; i < a.xyz.size(); ++i) {
        if (std::isnan(a.xyz[i - i % 3]) || std::isnan(a.xyz[i - i % 3 + 1]) ||
            std::isnan(a.xyz[i - i % 3 + 2])) {
            EXPECT_TRUE(std::isnan(b.xyz[i])) << file << " " << i;
            continue;
        }
        ax.push_back(a.xyz[i]);
        bx.push_back(b.xyz[i]);
    }
    EXPECT_LE(worstRatio(ax, bx, oracle(), 0x1p-23, 0x1p-24), 1.0) << file;
    EXPECT_EQ(a.extra, b.extra) << file;
    const std::string ib = readBytes(in), ob = readBytes(out);
    EXPECT_EQ(ob.substr(0, ob.find("DATA ")), ib.substr(0, ib.find("DATA "))) << file;
    EXPECT_NE(ob.find("DATA " + data + "\n"), std::string::npos) << file;
    const std::string check = checker("pcdcheck.py", out);
    EXPECT_NE(check.find("data=" + data + " "), std::string::npos) << check;
}

TEST(cli_transform, PcdMilkBinaryCompressedOnTheCpu) {
    pcdAgainstMatrices("milk.pcd", "cpu", "13704 points (0 NaN)", "binary_compressed");
}
TEST(cli_transform, PcdAsciiBunnyOnTheCpu) {
    pcdAgainstMatrices("bunny.pcd", "cpu", "397 points (0 NaN)", "ascii");
}
TEST(cli_transform, PcdOrganisedStereoScanCountsItsNaNPoints) {
    pcdAgainstMatrices("table_scene_mug_stereo_textured.pcd", "cpu", "307200 points (97920 NaN)",
                       "binary_compressed");
    const std::string check =
        checker("pcdcheck.py", tmp("pcd_cpu_table_scene_mug_stereo_textured.pcd"));
    EXPECT_NE(check.find("width=640 height=480 points=307200"), std::string::npos) << check;
    EXPECT_NE(check.find("finite points=209280 NaN/inf points=97920"), std::string::npos) << check;
}
#if VQM_TEST_GPU
TEST(cli_transform, PcdOrganisedStereoScanOnLavapipe) {
    pcdAgainstMatrices("table_scene_mug_stereo_textured.pcd", "gpu", "307200 points (97920 NaN)",
                       "binary_compressed");
}
#endif

TEST(cli_transform, PcdNormalsByTheInverseTransposeInEveryEncoding) {
    vqm::test::PcdSpec s;
    s.width = 40;
    s.height = 3;
    const std::string in = tmp("normals.pcd");
    writeBytes(in, vqm::test::makePcd(s));
    const glm::dmat3 nm = glm::transpose(glm::inverse(glm::dmat3(oracle())));
    for (const char* enc : {"pcd-binary", "pcd-ascii", "pcd-binary-compressed"}) {
        const std::string out = tmp(std::string("normals_") + enc + ".pcd");
        Args args{"transform", in, out, "--device", "cpu", "--out-format", enc};
        args.insert(args.end(), kTransform.begin(), kTransform.end());
        const Child c = run(args);
        ASSERT_EQ(c.code, 0) << c.err;
        const Loaded a = load(in), b = load(out);
        ASSERT_EQ(b.normals.size(), 3u * 120u) << enc;
        double worst = 0;
        for (std::size_t i = 0; i < a.normals.size(); i += 3) {
            const glm::dvec3 want =
                glm::normalize(nm * glm::dvec3(a.normals[i], a.normals[i + 1], a.normals[i + 2]));
            for (int k = 0; k < 3; ++k)
                worst = std::max(worst, std::abs(b.normals[i + k] - want[k]));
        }
        EXPECT_LE(worst, 1e-6) << enc;
        EXPECT_LE(worstRatio(a.xyz, b.xyz, oracle(), 0x1p-23, 0x1p-24), 1.0) << enc;
        EXPECT_EQ(a.extra, b.extra) << enc;
        EXPECT_EQ(b.layout.pcd->width, 40u);
        EXPECT_EQ(b.layout.pcd->height, 3u);
    }
}

// ---------------------------------------------------------------------------------------------
// Bad inputs: the exit code, one message line, no output, the input unchanged.

struct Bad {
    std::string name, inName, inBytes, outName;
    Args extra;
    int code;
    std::string message;
};

// A device index that does not exist is bad usage; without Vulkan any index is a failure.
#if VQM_TEST_GPU
constexpr int kBadDeviceCode = 2;
#else
constexpr int kBadDeviceCode = 1;
#endif

// LAZ, truncated and lying LAS headers, bad PCD, and conversions LAS and PCD cannot make.
const std::vector<Bad>& lasAndPcdBadInputs() {
    static const std::vector<Bad> cases = [] {
        vqm::test::LasSpec s;
        s.minor = 4;
        s.format = 6;
        const std::string las = vqm::test::makeLas(s);
        const auto f = vqm::test::parseLas(las);
        std::string laz = las, small = las, past = las;
        laz[104] = static_cast<char>(laz[104] | 0x80);
        vqm::test::putAt<std::uint16_t>(small, 94, 300);
        vqm::test::putAt<std::uint32_t>(past, 96, static_cast<std::uint32_t>(las.size() + 1));
        const std::string pcd = vqm::test::makePcd({});
        const std::string lazMessage = "LAZ (compressed LAS) is not supported";
        return std::vector<Bad>{
            {"LAZ by extension", "p.laz", las, "o.las", {}, 1, lazMessage},
            {"LAZ out", "p.las", las, "o.laz", {}, 1, lazMessage},
            {"LAZ by its compressed bit", "z.las", laz, "o.las", {}, 1, lazMessage},
            {"truncated LAS",
             "t.las",
             las.substr(0, f.pointOffset + 10 * f.recordLength + 3),
             "o.las",
             {},
             1,
             "point records of 30 bytes need"},
            {"LAS header size too small",
             "h.las",
             small,
             "o.las",
             {},
             1,
             "header size 300 is smaller than LAS 1.4's 375"},
            {"LAS offset to points past the end",
             "e.las",
             past,
             "o.las",
             {},
             1,
             "is past the end of the file"},
            {"LAS to PLY", "p.las", las, "o.ply", {}, 2, "its attributes would be lost in ply"},
            {"PLY to LAS",
             "l.ply",
             readBytes(kBunny),
             "o.las",
             {},
             2,
             "LAS is written from LAS only"},
            {"LAS shard",
             "p.las",
             las,
             "o.las",
             {"--points", "0:10"},
             2,
             "shards of LAS and PCD files are not supported"},
            {"truncated PCD",
             "t.pcd",
             pcd.substr(0, pcd.size() - 70),
             "o.pcd",
             {},
             1,
             "do not fit in the file's"},
            {"PCD to XYZ", "p.pcd", pcd, "o.xyz", {}, 2, "its attributes would be lost in xyz"},
        };
    }();
    return cases;
}

TEST(cli_transform, BadInputsLeaveNoOutputAndTheInputUnchanged) {
    const std::string xyzf = "property float x\nproperty float y\nproperty float z\n";
    const std::string bin = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + xyzf +
                            "end_header\n" + std::string(36, '\1');
    std::vector<Bad> cases{
        {"truncated binary PLY",
         "t.ply",
         bin.substr(0, bin.size() - 7),
         "o.ply",
         {},
         1,
         "ends inside vertex 2 of 3"},
        {"counts disagree",
         "c.ply",
         "ply\nformat ascii 1.0\nelement vertex 1\n" + xyzf + "end_header\n1 2 3\n4 5 6\n",
         "o.ply",
         {},
         1,
         "counts disagree with the data"},
        {"unknown property type",
         "u.ply",
         "ply\nformat ascii 1.0\nelement vertex 1\nproperty flt x\nend_header\n1\n",
         "o.ply",
         {},
         1,
         "unknown property type 'flt'"},
        {"non-numeric text",
         "n.xyz",
         "1 2 3\n1 2 x3\n",
         "o.xyz",
         {},
         1,
         "line 2: 'x3' is not a number"},
        {"unknown input extension", "p.e57", "1 2 3\n", "o.xyz", {}, 1, "unknown extension '.e57'"},
        {"unknown output extension",
         "p.xyz",
         "1 2 3\n",
         "o.e57",
         {},
         1,
         "unknown extension '.e57'"},
        {"raw size", "r.f32", std::string(13, '\0'), "o.f32", {}, 1, "not a multiple of 12"},
        {"lossy conversion", "l.ply", readBytes(kBunny), "o.f32", {}, 2, "cannot hold"},
        {"no output directory",
         "p.xyz",
         "1 2 3\n",
         "nodir/o.xyz",
         {},
         1,
         "cannot create the output in"},
        {"bad usage", "p.xyz", "1 2 3\n", "o.xyz", {"--precision", "half"}, 2, "--precision"},
        {"bad shard", "p.xyz", "1 2 3\n", "o.xyz", {"--points", "5"}, 2, "FIRST:COUNT"},
        {"bad device", "p.xyz", "1 2 3\n", "o.xyz", {"--device", "999"}, kBadDeviceCode, "999"},
    };
    cases.insert(cases.end(), lasAndPcdBadInputs().begin(), lasAndPcdBadInputs().end());
    for (const Bad& b : cases) {
        const std::string in = tmp(b.inName), out = tmp(b.outName);
        writeBytes(in, b.inBytes);
        Args args{"transform", in, out, "--translate", "1,2,3"};
        args.insert(args.end(), b.extra.begin(), b.extra.end());
        const Child c = run(args);
        EXPECT_EQ(c.code, b.code) << b.name << ": " << c.err;
        EXPECT_EQ(lines(c.err), 1) << b.name << ": " << c.err;
        EXPECT_EQ(c.err.rfind("vqm: ", 0), 0u) << b.name;
        EXPECT_NE(c.err.find(b.message), std::string::npos) << b.name << ": " << c.err;
        EXPECT_FALSE(exists(out)) << b.name;
        EXPECT_EQ(readBytes(in), b.inBytes) << b.name;
        EXPECT_EQ(leftovers(tempDir()), 0) << b.name;
    }
}

TEST(cli_transform, AFailedRunLeavesAnExistingOutputAsItWas) {
    const std::string in = tmp("trunc.f32"), out = tmp("old.f32");
    writeBytes(in, std::string(12 * 100 + 5, '\0'));
    writeBytes(out, "old contents");
    const Child c = run({"transform", in, out});
    EXPECT_EQ(c.code, 1);
    EXPECT_EQ(readBytes(out), "old contents");
}

TEST(cli_transform, OutputNamingTheInputIsRefused) {
    const std::string in = tmp("same.xyz"), link = tmp("same_link.xyz");
    writeBytes(in, "1 2 3\n");
    ::unlink(link.c_str());
    ASSERT_EQ(::link(in.c_str(), link.c_str()), 0);
    for (const std::string& out : {in, link}) {
        const Child c = run({"transform", in, out, "--translate", "1,0,0"});
        EXPECT_EQ(c.code, 2) << c.err;
        EXPECT_NE(c.err.find("OUT is the input"), std::string::npos) << c.err;
        EXPECT_EQ(readBytes(in), "1 2 3\n");
    }
}

TEST(cli_transform, UnwritableDirectoryFails) {
    // As root permission bits do not stop a write; /proc refuses new files for everyone.
    const Child c = run({"transform", kBunny, "/proc/vqm_out.ply"});
    EXPECT_EQ(c.code, 1) << c.err;
    EXPECT_EQ(lines(c.err), 1) << c.err;
    EXPECT_NE(c.err.find("cannot create the output in /proc/"), std::string::npos) << c.err;
    if (::geteuid() != 0) {
        const std::string dir = tmp("ro");
        ::mkdir(dir.c_str(), 0555);
        const Child r = run({"transform", kBunny, dir + "/o.ply"});
        EXPECT_EQ(r.code, 1) << r.err;
        EXPECT_NE(r.err.find("Permission denied"), std::string::npos) << r.err;
    }
}

TEST(cli_transform, AFullDiskFailsWithOneLineAndNoOutput) {
    // RLIMIT_FSIZE stands for a full disk: writes past it fail (EFBIG) with SIGXFSZ ignored.
    const std::string in = tmp("full.f32"), out = tmp("full_out.f32");
    const std::string bytes = makeF32(200000, 3);
    writeBytes(in, bytes);
    ChildSetup setup;
    setup.fileSizeLimit = 1 << 20;
    const Child c = run({"transform", in, out, "--scale", "2", "--device", "cpu"}, setup);
    EXPECT_EQ(c.code, 1) << c.err;
    EXPECT_EQ(lines(c.err), 1) << c.err;
    EXPECT_NE(c.err.find(out + ": write failed: File too large"), std::string::npos) << c.err;
    EXPECT_FALSE(exists(out));
    EXPECT_EQ(readBytes(in), bytes);
    EXPECT_EQ(leftovers(tempDir()), 0);
}

// ---------------------------------------------------------------------------------------------
// Large files: SIGTERM mid-stream, shards, and peak memory through the GPU path.

// 11.2 million points, 134.4 MB: larger than one 128 MiB binding.
const std::string& largeF32() {
    static const std::string path = [] {
        const std::string p = tmp("large.f32");
        writeBytes(p, makeF32(11'200'000, 11));
        return p;
    }();
    return path;
}

TEST(cli_transform, SigtermMidStreamLeavesNoOutput) {
    const std::string dir = tmp("sig");
    ::mkdir(dir.c_str(), 0755);
    ChildSetup setup;
    setup.killWhenDirHasTemp = dir;
    setup.killAtBytes = 4 << 20;
    // Text output is slow enough to be caught mid-stream.
    const Child c =
        run({"transform", largeF32(), dir + "/out.xyz", "--device", "cpu", "--precision", "double"},
            setup);
    EXPECT_EQ(c.code, 1) << c.err;
    EXPECT_NE(c.err.find("interrupted by SIGTERM"), std::string::npos) << c.err;
    EXPECT_FALSE(exists(dir + "/out.xyz"));
    EXPECT_EQ(leftovers(dir), 0);
}

TEST(cli_transform, SigintMidStreamLeavesNoOutput) {
    const std::string dir = tmp("sigint");
    ::mkdir(dir.c_str(), 0755);
    ChildSetup setup;
    setup.killWhenDirHasTemp = dir;
    setup.killAtBytes = 4 << 20;
    setup.killSignal = SIGINT;
    // Text output is slow enough to be caught mid-stream.
    const Child c =
        run({"transform", largeF32(), dir + "/out.xyz", "--device", "cpu", "--precision", "double"},
            setup);
    EXPECT_EQ(c.code, 1) << c.err;
    EXPECT_NE(c.err.find("interrupted by SIGINT"), std::string::npos) << c.err;
    EXPECT_FALSE(exists(dir + "/out.xyz"));
    EXPECT_EQ(leftovers(dir), 0);
}

TEST(cli_transform, ShardsConcatenateToTheWholeRun) {
    const std::string in = tmp("shard.f32");
    writeBytes(in, makeF32(1'000'003, 7));
    Args base{"--device", "cpu", "--quiet"};
    base.insert(base.end(), kTransform.begin(), kTransform.end());
    auto go = [&](const std::string& out, Args extra) {
        Args args{"transform", in, out};
        args.insert(args.end(), base.begin(), base.end());
        args.insert(args.end(), extra.begin(), extra.end());
        const Child c = run(args);
        EXPECT_EQ(c.code, 0) << c.err;
    };
    go(tmp("whole.f32"), {});
    std::string cat;
    const std::uint64_t per = 333'334;
    for (int s = 0; s < 4; ++s) {  // the last shard asks past the end: it gets what is left (0)
        const std::string out = tmp("part" + std::to_string(s) + ".f32");
        go(out, {"--points", std::to_string(s * per) + ":" + std::to_string(per)});
        cat += readBytes(out);
    }
    EXPECT_EQ(cat.size(), 12u * 1'000'003u);
    EXPECT_EQ(cat, readBytes(tmp("whole.f32")));
    // XYZ text too (its count is unknown: the reader skips lines).
    std::string text;
    for (int i = 0; i < 1000; ++i)
        text += std::to_string(i) + " " + std::to_string(-i) + " 0.5 #" + std::to_string(i) + "\n";
    writeBytes(tmp("shard.xyz"), text);
    std::string whole, parts;
    {
        const Child c =
            run({"transform", tmp("shard.xyz"), tmp("whole.xyz"), "--scale", "3", "--quiet"});
        EXPECT_EQ(c.code, 0) << c.err;
        whole = readBytes(tmp("whole.xyz"));
    }
    for (int s = 0; s < 3; ++s) {
        const Child c = run({"transform", tmp("shard.xyz"), tmp("part.xyz"), "--scale", "3",
                             "--quiet", "--points", std::to_string(s * 400) + ":400"});
        EXPECT_EQ(c.code, 0) << c.err;
        parts += readBytes(tmp("part.xyz"));
    }
    EXPECT_EQ(parts, whole);
}

void largeFile(const std::string& device) {
    const std::string out = tmp("large_out_" + device + ".f32");
    Args args{"transform", largeF32(), out, "--device", device, "--verify"};
    args.insert(args.end(), kTransform.begin(), kTransform.end());
    const Child c = run(args);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_NE(c.err.find("11200000 points"), std::string::npos) << c.err;
    EXPECT_NE(c.err.find("a uniform sample of 5600000 points (1 in 2)"), std::string::npos)
        << c.err;
    // 134 MB through each stage: every one of them took measurable time.
    EXPECT_GT(expectStageTimes(c.err), 0.0);
    EXPECT_EQ(c.err.find("(read 0 s"), std::string::npos) << c.err;
    EXPECT_EQ(c.err.find(", transform 0 s,"), std::string::npos) << c.err;
    EXPECT_EQ(c.err.find(", write 0 s)"), std::string::npos) << c.err;
    std::printf("[ measured ] %s: %s", device.c_str(), c.err.c_str());
    std::printf("[ measured ] peak RSS %.1f MiB for a %.1f MiB file\n",
                static_cast<double>(c.maxRssKiB) / 1024.0, 11.2e6 * 12 / 1048576.0);
    EXPECT_LE(c.maxRssKiB, 512 * 1024) << "peak resident memory beyond 512 MiB";
    // Spot checks against the matrix, all through the file.
    const std::string inB = readBytes(largeF32()), outB = readBytes(out);
    ASSERT_EQ(inB.size(), outB.size());
    const auto* pin = reinterpret_cast<const float*>(inB.data());
    const auto* pout = reinterpret_cast<const float*>(outB.data());
    std::vector<double> in, got;
    for (std::size_t i = 0; i < 11'200'000; i += 9973)
        for (int k = 0; k < 3; ++k) {
            in.push_back(pin[3 * i + k]);
            got.push_back(pout[3 * i + k]);
        }
    EXPECT_LE(worstRatio(in, got, oracle(), 0x1p-23, 0x1p-24), 1.0);
}

#if VQM_TEST_GPU
TEST(cli_transform, LargerThan128MiBThroughTheGpuPathInBoundedMemory) {
    largeFile("gpu");
}
#endif
TEST(cli_transform, LargerThan128MiBOnTheCpuPathInBoundedMemory) {
    largeFile("cpu");
}

TEST(cli_transform, ProgressBarOnATerminal) {
    // Standard error on a pseudo-terminal: the bar is drawn (and cleared), then the summary.
    // The paths are made before the fork: the child only execs.
    const std::string in = largeF32(), out = tmp("tty_out.f32");
    int master = -1;
    const pid_t pid = ::forkpty(&master, nullptr, nullptr, nullptr);
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::execl(VQM_CLI_PATH, VQM_CLI_PATH, "transform", in.c_str(), out.c_str(), "--device", "cpu",
                "--precision", "double", static_cast<char*>(nullptr));
        ::_exit(127);
    }
    std::string text;
    char buf[4096];
    for (ssize_t n; (n = ::read(master, buf, sizeof buf)) > 0;)
        text.append(buf, static_cast<std::size_t>(n));
    int status = 0;
    ::waitpid(pid, &status, 0);
    ::close(master);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << text;
    EXPECT_NE(text.find("\rvqm: "), std::string::npos) << text;
    EXPECT_NE(text.find(" / 11.2 M points ("), std::string::npos) << text;
    EXPECT_NE(text.find("s left"), std::string::npos) << text;
    EXPECT_NE(text.find("vqm: transform: 11200000 points"), std::string::npos) << text;
    // --quiet: nothing at all, terminal or not.
    const Child q = run({"transform", largeF32(), tmp("tty_q.f32"), "--quiet", "--device", "cpu"});
    EXPECT_EQ(q.err, "");
}

TEST(cli_transform, HelpAndQuiet) {
    const Child h = run({"transform", "--help"});
    EXPECT_EQ(h.code, 0);
    const Child q = run({"transform", kBunny, tmp("q.ply"), "--quiet", "--device", "cpu"});
    EXPECT_EQ(q.code, 0);
    EXPECT_EQ(q.err, "");
    const Child usage = run({"transform", kBunny});
    EXPECT_EQ(usage.code, 2);
    EXPECT_NE(usage.err.find("needs IN and OUT"), std::string::npos);
}

}  // namespace
