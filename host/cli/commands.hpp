// The vqm commands, without main(): `vqm apply` streams x y z points from standard input to
// standard output through a PointEngine; runVqm() dispatches argv to it.
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string_view>

#include "transform_options.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::cli {

enum class Precision { float32, float64 };

struct ApplyOptions {
    TransformChain chain;
    Precision precision = Precision::float64;
    bool summary = false;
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
};
// Resolves the chain (see resolve()); fails (ExitCode::failure) when --invert meets a singular
// M, or the transform overflows (in float when `precision` is float32).
Result<ResolvedChain> resolveForApply(const TransformChain& chain, Precision precision);

// The seam where the points are transformed: the CPU reference now; a Vulkan device (the
// --device option) implements the same interface. An engine may keep state between batches
// (a device context, buffers); batches arrive in input order.
class PointEngine {
  public:
    virtual ~PointEngine() = default;
    // How --summary names it: "cpu reference".
    virtual std::string_view name() const = 0;
    // Transforms the packed x,y,z triples of one batch in place by chain.transform (float:
    // chain.transformFloat). xyz.size() is a multiple of 3; on failure xyz is unspecified.
    virtual Status transformBatch(const ResolvedChain& chain, std::span<float> xyz) = 0;
    virtual Status transformBatch(const ResolvedChain& chain, std::span<double> xyz) = 0;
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
ExitCode runApply(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                  const StreamFds& fds);

// The whole command: parse, --help, resolve, run.
ExitCode applyCommand(std::span<const std::string_view> args, const StreamFds& fds);

// The whole tool: args are argv[1..]. `vqm --help`, `vqm --version`, `vqm apply ...`.
ExitCode runVqm(std::span<const std::string_view> args, const StreamFds& fds);

std::string_view applyHelp();
std::string_view vqmHelp();
std::string_view vqmVersion();

// Writes "vqm: <message>\n" to fd in one write.
void reportError(int fd, std::string_view message);

}  // namespace vqm::cli
