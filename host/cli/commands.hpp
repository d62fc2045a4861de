// The vqm tool without main(): runVqm() dispatches argv through the command table
// (command_table.hpp: apply, transform, devices, bench, pose, skin, render), and what every
// command shares (exit codes, writing text and errors, the PointEngine seam). `vqm apply` streams
// x y z points from standard input to standard output through a PointEngine.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "device_option.hpp"
#include "engine_options.hpp"
#include "transform_options.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::cli {

enum class Precision { float32, float64 };

struct ApplyOptions {
    TransformChain chain;
    Precision precision = Precision::float64;
    bool summary = false;
    bool verify = false;
    DeviceChoice device;   // --device, auto by default
    EngineOptions engine;  // --form
    bool help = false;
    // Not on the command line: tests set small values to cross every boundary.
    std::size_t batchPoints = 65536;
    std::size_t readBlockBytes = std::size_t(1) << 20;
};

// Parses the arguments after "apply". Every error is a usage error (ExitCode::usage).
Result<ApplyOptions> parseApplyOptions(std::span<const std::string_view> args);

// The chain resolved once into the single transform, in both precisions.
struct ResolvedChain {
    VQMd transform;
    VQM transformFloat;  // transform cast to float, checked finite
    double normM = 0.0;  // ||M||_F of transform
    double normV = 0.0;  // |v|_inf of transform
};
// Resolves the chain (see resolve()); fails (ExitCode::failure) when --invert meets a singular
// M, or the transform overflows (in float when `precision` is float32).
Result<ResolvedChain> resolveForApply(const TransformChain& chain, Precision precision);

// The seam where the points are transformed: the CPU reference (for tests and --verify), the
// native CPU path and a Vulkan device (engines.hpp, the --device option). An engine may keep
// state between batches (a device context, buffers); batches arrive in input order.
class PointEngine {
  public:
    virtual ~PointEngine() = default;
    // How --summary names it: "cpu reference", "cpu native (avx2), 2 threads",
    // "lavapipe: llvmpipe (LLVM 15.0.6, 256 bits)".
    virtual std::string_view name() const = 0;
    // Transforms the packed x,y,z triples of one batch in place by chain.transform (float:
    // chain.transformFloat). xyz.size() is a multiple of 3; on failure xyz is unspecified.
    virtual Status transformBatch(const ResolvedChain& chain, std::span<float> xyz) = 0;
    virtual Status transformBatch(const ResolvedChain& chain, std::span<double> xyz) = 0;

    // The --verify bound on |result - exact| for each coordinate of the point r of the last
    // batch: 16 eps (|v|_inf + ||M||_F |r|_2), eps the machine epsilon of `precision` (2^-23 for
    // float, 2^-52 for double), as the native and GPU tests bound them. An engine that computes
    // part of a double batch in float (the GPU) widens it.
    virtual double errorBound(const ResolvedChain& chain, Precision precision,
                              const Vec3<double>& r) const;
    // Seconds the device itself spent (GPU timestamps) over all batches; negative when unknown.
    virtual double deviceSeconds() const { return -1.0; }
};

// A PointEngine whose two batch overloads are one template: Derived::run(transform, xyz), with
// chain.transformFloat for a float batch and chain.transform for a double one.
template <class Derived>
class TypedPointEngine : public PointEngine {
  public:
    Status transformBatch(const ResolvedChain& chain, std::span<float> xyz) override {
        return static_cast<Derived&>(*this).run(chain.transformFloat, xyz);
    }
    Status transformBatch(const ResolvedChain& chain, std::span<double> xyz) override {
        return static_cast<Derived&>(*this).run(chain.transform, xyz);
    }
};

// vqm::TransformPointsJob, in place, on the calling thread.
std::unique_ptr<PointEngine> makeCpuReferenceEngine();

// File descriptors a command reads and writes (tests pass temporary files).
struct StreamFds {
    int in = 0;
    int out = 1;
    int err = 2;
};

// Streams the points through `engine` batch by batch and returns the exit code. On an error
// (a bad line, a failed read or write, a failed batch) it prints one "vqm: ..." line to err
// and returns ExitCode::failure; the output then holds the points before the bad line (or
// the batches before the failed one), whole lines only, and must not be taken as complete.
// With options.verify every point is also transformed in double by the CPU reference; the
// largest difference goes into the summary and one beyond errorBound() fails the command.
// `choice` (--device's reason, e.g. "auto: ...") is appended to the summary when not empty.
ExitCode runApply(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                  const StreamFds& fds, std::string_view choice = {});

// The whole command: parse, --help, resolve, run.
ExitCode applyCommand(std::span<const std::string_view> args, const StreamFds& fds);

// The whole tool: args are argv[1..]. `vqm --help`, `vqm --version`, `vqm help NAME` and
// `vqm NAME ...` for every command of the table.
ExitCode runVqm(std::span<const std::string_view> args, const StreamFds& fds);

std::string_view applyHelp();
// The example paragraph that ends vqm apply --help and vqm --help.
std::string_view applyExample();
std::string_view vqmHelp();
std::string_view vqmVersion();

// Writes "vqm: <message>\n" to fd in one write.
void reportError(int fd, std::string_view message);

// Writes text to fds.out (--help, --version, JSON reports): success, or one error line and
// failure when standard output fails (vqm --help > /dev/full).
ExitCode writeText(const StreamFds& fds, std::string_view text);
// Writes all of `text` to `fd`, retrying short writes and EINTR; false on any other failure.
bool writeAll(int fd, std::string_view text);

// What a command does first: `options` is its parse of the arguments (with a `help` flag). A
// usage error is one line and ExitCode::usage, --help writes `help`; either way `code` is set
// and nothing is returned. Otherwise the options, for the command to go on.
template <class O>
std::optional<O> startCommand(Result<O> options, std::string_view help, const StreamFds& fds,
                              ExitCode& code) {
    if (!options) reportError(fds.err, options.error().message);
    if (!options) code = ExitCode::usage;
    if (options && options->help) code = writeText(fds, help);
    if (!options || options->help) return std::nullopt;
    return std::move(*options);
}

// Writes the file `out` whole or not at all: `write` fills a new temporary file beside it (open
// as `fd`, named `path`; by fd or by name), which is renamed onto `out` once `write` succeeded
// and the file is closed. On any failure (the message names `out`; `write`'s own error as it is)
// the temporary file is removed and `out` is left as it was.
Status writeFileAtomically(const std::string& out,
                           const std::function<Status(int fd, const std::string& path)>& write);

}  // namespace vqm::cli
