// Fault tests: what vqm does when the world fails under it. A device that runs out of memory (the
// test hook VQM_TEST_FAIL_DEVICE_ALLOCATION of host/gpu/src/buffer.cpp), a missing Vulkan driver or
// loader, a full disk while writing (RLIMIT_FSIZE in a child with SIGXFSZ ignored), SIGKILL in the
// middle of a transform, and inputs at the limits (counts past 32 bits, headers claiming more than
// the file holds, zero-length files, deeply nested or enormous glTF JSON). Every error is one line
// and a non-zero exit, the input is never modified, and nothing stays under the final output
// name. Suite `faults`; the GPU cases (VQM_TEST_GPU) fail, never skip, without a Vulkan device.
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/io/point_file.hpp"
#include "vqm_cli_test_support.hpp"
#include "vqm_file_test_support.hpp"
#if VQM_TEST_GLTF
#include "vqm/gltf/model.hpp"
#endif
#if VQM_TEST_GPU
#include "vqm/gpu/transform_points.hpp"
#include "vqm_gpu_test_support.hpp"
#endif

namespace {

using vqm::test::readBytes;
using vqm::test::writeBytes;
using Args = std::vector<std::string>;
using Env = std::vector<std::pair<std::string, std::string>>;

std::string tmp(const std::string& name) {
    return vqm::test::tempDir("vqm_faults") + "/" + name;
}
bool exists(const std::string& path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0;
}
int lines(const std::string& s) {
    return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
}
// The temporary outputs (".NAME.vqm-XXXXXX") in dir.
std::vector<std::string> temporaries(const std::string& dir) {
    std::vector<std::string> found;
    if (DIR* d = ::opendir(dir.c_str())) {
        while (dirent* e = ::readdir(d))
            if (std::strstr(e->d_name, ".vqm-") != nullptr) found.push_back(dir + "/" + e->d_name);
        ::closedir(d);
    }
    return found;
}
// A fresh directory per case, so that leftovers are counted for that case only.
std::string freshDir(const std::string& name) {
    const std::string d = tmp(name);
    ::mkdir(d.c_str(), 0755);
    return d;
}

std::string makeF32(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> d(-100.0f, 100.0f);
    std::string bytes(n * 12, '\0');
    std::vector<float> v(3 * n);
    for (float& x : v) x = d(rng);
    std::memcpy(bytes.data(), v.data(), bytes.size());
    return bytes;
}

struct Child {
    int code = -1;  // exit status, or -signal
    std::string out, err;
};
struct ChildSetup {
    Env env;                               // set (or, with an empty value, unset) in the child
    rlim_t fileSizeLimit = RLIM_INFINITY;  // RLIMIT_FSIZE with SIGXFSZ ignored: a full disk
    std::string killWhenTempIn;            // SIGKILL once a temporary output here holds
    long killAtBytes = 0;                  // at least this many bytes
    std::string input = "/dev/null";       // standard input
};

// `vqm ARGS` as a child process (the built binary), standard output and error captured.
Child runVqm(const Args& args, const ChildSetup& setup = {}) {
    static int serial = 0;
    const std::string outPath = tmp("stdout" + std::to_string(serial)),
                      errPath = tmp("stderr" + std::to_string(serial++));
    std::vector<std::string> argvStore{VQM_CLI_PATH};
    argvStore.insert(argvStore.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argvStore) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int out = ::open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int in = ::open(setup.input.c_str(), O_RDONLY);
        ::dup2(in, 0);
        ::dup2(out, 1);
        ::dup2(err, 2);
        for (const auto& [k, v] : setup.env) {
            if (v.empty())
                ::unsetenv(k.c_str());
            else
                ::setenv(k.c_str(), v.c_str(), 1);
        }
        if (setup.fileSizeLimit != RLIM_INFINITY) {
            ::signal(SIGXFSZ, SIG_IGN);
            const rlimit rl{setup.fileSizeLimit, setup.fileSizeLimit};
            ::setrlimit(RLIMIT_FSIZE, &rl);
        }
        ::execv(VQM_CLI_PATH, argv.data());
        ::_exit(127);
    }
    if (!setup.killWhenTempIn.empty()) {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
        bool killed = false;
        while (!killed && std::chrono::steady_clock::now() < deadline) {
            for (const auto& t : temporaries(setup.killWhenTempIn)) {
                struct stat st {};
                if (::stat(t.c_str(), &st) == 0 && st.st_size >= setup.killAtBytes) {
                    ::kill(pid, SIGKILL);
                    killed = true;
                    break;
                }
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        EXPECT_TRUE(killed) << "the temporary output never reached " << setup.killAtBytes;
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    Child c;
    c.code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    c.out = readBytes(outPath);
    c.err = readBytes(errPath);
    ::unlink(outPath.c_str());
    ::unlink(errPath.c_str());
    return c;
}

// The failure every fault must end in: exit 1, one line naming `what`, the input as it was,
// nothing under OUT and no temporary file beside it.
void expectCleanFailure(const Child& c, const std::string& what, const std::string& in,
                        const std::string& inBytes, const std::string& out) {
    EXPECT_EQ(c.code, 1) << c.err;
    EXPECT_EQ(lines(c.err), 1) << c.err;
    EXPECT_NE(c.err.find(what), std::string::npos) << c.err;
    EXPECT_EQ(c.err.rfind("vqm: ", 0), 0u) << c.err;
    EXPECT_EQ(readBytes(in), inBytes);
    EXPECT_FALSE(exists(out)) << out;
    const std::string dir = out.substr(0, out.rfind('/'));
    EXPECT_TRUE(temporaries(dir).empty()) << temporaries(dir).front();
}

// ---------------------------------------------------------------------------------------------
// A device out of memory

#if VQM_TEST_GPU
// Sets an environment variable for one scope of this process.
class ScopedEnv {
  public:
    ScopedEnv(const char* name, const char* value) : name_(name) { ::setenv(name, value, 1); }
    ~ScopedEnv() { ::unsetenv(name_); }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

  private:
    const char* name_;
};

class faults_gpu : public vqm::test::gpu::GpuTest {};

TEST_F(faults_gpu, AnAllocationFailureFailsTheJobWhichThenRunsAgain) {
    vqm::gpu::Context& ctx = open();
    const std::size_t n = 100'003;
    std::vector<float> in(3 * n, 1.5f), out(3 * n, -7.0f);
    const vqm::VQM t =
        vqm::VQM::fromTRS({1, 2, 3}, vqm::quatWXYZ(1.0f, 0.0f, 0.0f, 0.0f), {2, 2, 2}).value();
    vqm::TransformPointsJob<float> job;
    job.transform = t;
    job.input = {in.data(), n, 3};
    job.output = {out.data(), n, 3};
    {
        ScopedEnv oom("VQM_TEST_FAIL_DEVICE_ALLOCATION", "0");
        const vqm::Status s = vqm::gpu::run(ctx, job);
        ASSERT_FALSE(s);
        // The cause survives beside the message: the code and the VkResult of the failed call.
        EXPECT_EQ(s.error().code, vqm::Errc::out_of_device_memory);
        EXPECT_TRUE(vqm::isDeviceError(s.error().code));
        EXPECT_EQ(s.error().vkResult, static_cast<std::int32_t>(VK_ERROR_OUT_OF_DEVICE_MEMORY));
        EXPECT_NE(s.error().message.find("vkAllocateMemory failed: VK_ERROR_OUT_OF_DEVICE_MEMORY"),
                  std::string::npos)
            << s.error().message;
        EXPECT_EQ(s.error().message.find('\n'), std::string::npos);
    }
    // The context survives the failure: the same job then runs.
    const vqm::Status s = vqm::gpu::run(ctx, job);
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_EQ(out[0], 4.0f);
    EXPECT_EQ(out[3 * n - 1], 6.0f);
}

TEST(faults, OutOfDeviceMemoryFailsVqmTransformWithOneLine) {
    const std::string dir = freshDir("oom");
    const std::string in = dir + "/in.f32", out = dir + "/out.f32";
    const std::string bytes = makeF32(50'000, 1);
    writeBytes(in, bytes);
    for (const char* after : {"0", "1"}) {  // the first allocation, and a later one
        SCOPED_TRACE(std::string("allocations before the failure: ") + after);
        ChildSetup s;
        s.env = {{"VQM_TEST_FAIL_DEVICE_ALLOCATION", after}};
        const Child c = runVqm({"transform", in, out, "--scale", "2", "--device", "gpu"}, s);
        expectCleanFailure(c, "VK_ERROR_OUT_OF_DEVICE_MEMORY", in, bytes, out);
    }
    ChildSetup s;
    s.env = {{"VQM_TEST_FAIL_DEVICE_ALLOCATION", "0"}};
    s.input = dir + "/points.xyz";
    writeBytes(s.input, "1 2 3\n4 5 6\n");
    const Child a = runVqm({"apply", "--device", "gpu", "--scale", "2"}, s);
    EXPECT_EQ(a.code, 1) << a.err;
    EXPECT_EQ(lines(a.err), 1) << a.err;
    EXPECT_NE(a.err.find("VK_ERROR_OUT_OF_DEVICE_MEMORY"), std::string::npos) << a.err;
}
#endif

// ---------------------------------------------------------------------------------------------
// No Vulkan driver, no Vulkan loader

struct NoVulkan {
    const char* what;
    Env env;
};
const NoVulkan kNoVulkan[] = {
    {"no ICD",
     {{"VK_ICD_FILENAMES", "/nonexistent/icd.json"}, {"VK_DRIVER_FILES", "/nonexistent/icd.json"}}},
    {"no loader", {{"VQM_VULKAN_LOADER", "/nonexistent/libvulkan.so.1"}}},
};

TEST(faults, WithoutVulkanDeviceGpuFailsWithOneLineAndAutoUsesTheCpu) {
    const std::string dir = freshDir("novulkan");
    const std::string in = dir + "/in.f32", out = dir + "/out.f32", ref = dir + "/ref.f32";
    const std::string bytes = makeF32(20'000, 2);
    writeBytes(in, bytes);
    const Args chain{"--rotate", "0,0,1,30", "--translate", "1,2,3"};
    auto with = [&](Args a) {
        a.insert(a.end(), chain.begin(), chain.end());
        return a;
    };
    const Child cpu = runVqm(with({"transform", in, ref, "--device", "cpu", "--quiet"}));
    ASSERT_EQ(cpu.code, 0) << cpu.err;
    for (const auto& nv : kNoVulkan) {
        SCOPED_TRACE(nv.what);
        ChildSetup s;
        s.env = nv.env;
        s.input = dir + "/points.xyz";
        writeBytes(s.input, "1 2 3\n");
        const Child gpu = runVqm(with({"transform", in, out, "--device", "gpu"}), s);
        expectCleanFailure(gpu, "Vulkan", in, bytes, out);
        const Child gpuApply = runVqm(with({"apply", "--device", "gpu"}), s);
        EXPECT_EQ(gpuApply.code, 1) << gpuApply.err;
        EXPECT_EQ(lines(gpuApply.err), 1) << gpuApply.err;

        const Child autoRun = runVqm(with({"transform", in, out, "--device", "auto"}), s);
        ASSERT_EQ(autoRun.code, 0) << autoRun.err;
        EXPECT_NE(autoRun.err.find("cpu"), std::string::npos) << autoRun.err;
        EXPECT_EQ(readBytes(out), readBytes(ref));  // the native path, bit for bit
        ::unlink(out.c_str());
    }
}

// ---------------------------------------------------------------------------------------------
// A full disk

TEST(faults, AFullDiskFailsEveryWriterWithOneLineAndNoOutput) {
    const std::string dir = freshDir("full");
    const std::string in = dir + "/in.f32";
    const std::string bytes = makeF32(100'000, 3);  // 1.2 MB in, more out
    writeBytes(in, bytes);
    std::vector<Args> devices{{"--device", "cpu"}};
#if VQM_TEST_GPU
    devices.push_back({"--device", "gpu"});
#endif
    for (const char* ext : {"f32", "f64", "xyz", "ply"}) {
        for (const auto& device : devices) {
            SCOPED_TRACE(std::string(ext) + " " + device[1]);
            const std::string out = dir + "/out." + ext;
            ChildSetup s;
            s.fileSizeLimit = 256 << 10;
            Args a{"transform", in, out, "--scale", "2"};
            a.insert(a.end(), device.begin(), device.end());
            const Child c = runVqm(a, s);
            expectCleanFailure(c, "File too large", in, bytes, out);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// SIGKILL mid-stream: no handler runs, so the temporary file stays (a later run or the user
// removes it), but the final name never holds a partial output and the input is untouched.

TEST(faults, SigkillMidTransformLeavesTheInputAndNoFinalOutput) {
    const std::string dir = freshDir("kill");
    const std::string in = dir + "/in.f32", out = dir + "/out.xyz";
    const std::string bytes = makeF32(3'000'000, 4);
    writeBytes(in, bytes);
    ChildSetup s;
    s.killWhenTempIn = dir;
    s.killAtBytes = 1 << 20;
    // Text output in double is slow enough to be caught mid-stream.
    const Child c = runVqm({"transform", in, out, "--rotate", "0,0,1,30", "--device", "cpu",
                            "--precision", "double", "--quiet"},
                           s);
    EXPECT_EQ(c.code, -SIGKILL) << c.err;
    EXPECT_EQ(readBytes(in), bytes);
    EXPECT_FALSE(exists(out));
    const auto left = temporaries(dir);
    EXPECT_EQ(left.size(), 1u);  // the temporary, under its own name only
    for (const auto& t : left) ::unlink(t.c_str());

    // A run after the kill writes the whole output.
    const Child again = runVqm({"transform", in, dir + "/out.f32", "--device", "cpu", "--quiet"});
    EXPECT_EQ(again.code, 0) << again.err;
    EXPECT_EQ(readBytes(dir + "/out.f32"), bytes);
}

// ---------------------------------------------------------------------------------------------
// Limits: sizes past 32 bits, headers that claim more than the file holds, zero-length files.
// In process (runTool), through the command's error path.

// `vqm transform IN OUT --device cpu` on a file holding `bytes`; expects one error line with
// `what`, exit 1, the input unchanged and no output.
void expectRejected(const std::string& name, const std::string& bytes, const std::string& what) {
    SCOPED_TRACE(name);
    const std::string dir = freshDir("limits_" + name);
    const std::string in = dir + "/" + name, out = dir + "/out" + name.substr(name.rfind('.'));
    writeBytes(in, bytes);
    const auto r = vqm::test::runTool({"transform", in, out, "--device", "cpu", "--quiet"});
    EXPECT_EQ(r.code, vqm::cli::ExitCode::failure) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    EXPECT_EQ(readBytes(in), bytes);
    EXPECT_FALSE(exists(out));
    EXPECT_TRUE(temporaries(dir).empty());
}

std::string plyHeader(const char* encoding, const std::string& count, const char* extra = "") {
    return std::string("ply\nformat ") + encoding + " 1.0\nelement vertex " + count +
           "\nproperty float x\nproperty float y\nproperty float z\n" + extra + "end_header\n";
}

TEST(faults, CountsPast32BitsAndLyingHeadersAreErrors) {
    const std::string two = makeF32(2, 5);
    for (const char* count : {"8589934592", "4294967297", "4294967296", "18446744073709551615"}) {
        expectRejected(std::string("count") + count + ".ply",
                       plyHeader("binary_little_endian", count) + two, "truncated");
        expectRejected(std::string("ascii") + count + ".ply",
                       plyHeader("ascii", count) + "1 2 3\n4 5 6\n", "truncated");
    }
    // Past 64 bits: not a count.
    expectRejected("count2p64.ply", plyHeader("ascii", "18446744073709551616") + "1 2 3\n",
                   "not a count");
    // A list of 2^32 - 1 floats (16 GiB claimed, 4 bytes present): an error, no 16 GiB.
    expectRejected("list.ply",
                   plyHeader("binary_little_endian", "1", "property list uint float l\n") +
                       std::string(12, '\0') + "\xff\xff\xff\xff" + "abcd",
                   "truncated");
    // More vertices claimed than present, in each encoding.
    expectRejected("short-le.ply", plyHeader("binary_little_endian", "10") + two, "vertex 2 of 10");
    expectRejected("short-be.ply", plyHeader("binary_big_endian", "10") + two, "vertex 2 of 10");
    expectRejected("short-ascii.ply", plyHeader("ascii", "10") + "1 2 3\n", "vertex 1 of 10");
    // A raw file that ends inside a point.
    expectRejected("partial.f32", two + "xyz", "not a multiple of 12");
    expectRejected("partial.f64", std::string(25, '\0'), "not a multiple of 24");
    // PCD: POINTS larger than the data, and a count past 32 bits.
    const std::string pcd =
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1000\nDATA binary\n";
    expectRejected("short.pcd", pcd + two, "short.pcd");
    std::string huge = pcd;
    for (const char* key : {"WIDTH 1000", "POINTS 1000"}) {
        const auto at = huge.find(key);
        huge.replace(at, std::strlen(key),
                     std::string(key).substr(0, std::strlen(key) - 4) + "8589934592");
    }
    expectRejected("huge.pcd", huge + two, "huge.pcd");
}

TEST(faults, ZeroLengthFiles) {
    // Formats with a header: an error naming the file. Headerless formats: zero points, an
    // empty output, exit 0.
    for (const char* name : {"empty.ply", "empty.las", "empty.pcd"}) expectRejected(name, "", name);
    for (const char* name : {"empty.f32", "empty.f64", "empty.xyz"}) {
        SCOPED_TRACE(name);
        const std::string dir = freshDir(std::string("zero_") + name);
        const std::string in = dir + "/" + name, out = dir + "/out" + std::strchr(name, '.');
        writeBytes(in, "");
        const auto r = vqm::test::runTool({"transform", in, out, "--device", "cpu", "--quiet"});
        EXPECT_EQ(r.code, vqm::cli::ExitCode::success) << r.err;
        EXPECT_TRUE(r.err.empty()) << r.err;
        EXPECT_TRUE(exists(out));
        EXPECT_EQ(readBytes(out), "");
        EXPECT_TRUE(temporaries(dir).empty());
    }
}

#if VQM_TEST_GLTF
// glTF JSON at the limits: the loader fails with one line (or loads), never crashes.
std::string gltfWith(const std::string& extra) {
    return R"({"asset":{"version":"2.0"},"nodes":[{"name":"a"}],"scenes":[{"nodes":[0]}])" + extra +
           "}";
}

void expectGltfError(const std::string& name, const std::string& json, const std::string& what) {
    SCOPED_TRACE(name);
    const auto m = vqm::gltf::loadFromMemory(
        std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(json.data()),
                                       json.size()),
        name, tmp(""));
    ASSERT_FALSE(m) << name << " loaded";
    EXPECT_EQ(m.error().message.find('\n'), std::string::npos) << m.error().message;
    EXPECT_NE(m.error().message.find(what), std::string::npos) << m.error().message;
}

TEST(faults, DeeplyNestedAndEnormousGltfJson) {
    // 100,000 nested arrays in a node's extras, and as the whole document.
    const std::size_t depth = 100'000;
    const std::string nested = std::string(depth, '[') + std::string(depth, ']');
    const std::string extras =
        R"({"asset":{"version":"2.0"},"nodes":[{"name":"a","extras":)" + nested + "}]}";
    // tinygltf recursed through it until the stack overflowed; now refused before parsing.
    expectGltfError("nested.gltf", extras, "nested deeper than");
    expectGltfError("nested-document.gltf", nested, "nested-document.gltf");
    // Unterminated nesting.
    expectGltfError("unterminated.gltf", std::string(depth, '{'), "unterminated.gltf");
    // A buffer claiming 1 TiB with 4 bytes of data, and a view past it.
    expectGltfError(
        "huge-buffer.gltf",
        gltfWith(
            R"(,"buffers":[{"byteLength":1099511627776,"uri":"data:application/octet-stream;base64,AAAAAA=="}])"),
        "huge-buffer.gltf");
    // A node index past 32 bits and a child that is not there.
    expectGltfError("huge-index.gltf",
                    R"({"asset":{"version":"2.0"},"nodes":[{"children":[4294967297]}]})",
                    "huge-index.gltf");
    // 1,000,000 nodes in one chain (enormous, and deep as a tree): loads or fails, in one line.
    std::string chain = R"({"asset":{"version":"2.0"},"nodes":[)";
    const int nodes = 1'000'000;
    for (int i = 0; i < nodes; ++i) {
        chain += i + 1 < nodes ? "{\"children\":[" + std::to_string(i + 1) + "]}," : "{}";
    }
    chain += "]}";
    const auto big = vqm::gltf::loadFromMemory(
        std::span<const unsigned char>(reinterpret_cast<const unsigned char*>(chain.data()),
                                       chain.size()),
        "chain.gltf", tmp(""));
    if (big) {
        EXPECT_EQ(big->parents().size(), static_cast<std::size_t>(nodes));
    } else {
        EXPECT_EQ(big.error().message.find('\n'), std::string::npos) << big.error().message;
    }
}
#endif

}  // namespace
