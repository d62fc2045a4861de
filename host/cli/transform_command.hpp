// `vqm transform IN OUT [TRANSFORM] [--device D] [--precision auto|float|double] [--verify]
// [--quiet] [--in-format F] [--out-format F] [--points FIRST:COUNT]`: transforms a point file
// (PLY, XYZ text, raw .f32/.f64; vqm/io/point_file.hpp) into a new file, streamed in chunks
// through a PointEngine, with every other attribute kept.
//
// Streaming: a reader thread fills chunk k+1 while the engine transforms chunk k on the calling
// thread and a writer thread drains chunk k-1; three chunks of batchPoints points exist at any
// time, so memory is bounded whatever the file's size (see transformHelp for the figures).
//
// Safety: the output goes to a temporary file beside OUT (".NAME.vqm-XXXXXX") that is renamed
// onto OUT only once complete; on any error or on SIGINT/SIGTERM it is removed, so OUT is either
// absent (or its old contents) or whole. IN is only ever opened for reading; OUT naming IN (the
// same path, or the same file by device and inode: a link) is refused.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "commands.hpp"
#include "vqm/io/point_file.hpp"

namespace vqm::cli {

struct TransformFileOptions {
    enum class PrecisionMode { automatic, float32, float64 };
    std::string in, out;
    TransformChain chain;
    DeviceChoice device;
    EngineOptions engine;  // --form
    PrecisionMode precision = PrecisionMode::automatic;
    bool verify = false;
    bool quiet = false;
    bool help = false;
    std::optional<io::FileSpec> inFormat, outFormat;
    // --points FIRST:COUNT
    std::optional<std::uint64_t> first, count;
    // Not on the command line: tests set small values to cross every boundary.
    std::size_t batchPoints = std::size_t(1) << 19;
    std::uint64_t verifyAllUpTo = 10'000'000;  // above: a uniform sample of about this many
};

// Parses the arguments after "transform". Every error is a usage error.
Result<TransformFileOptions> parseTransformFileOptions(std::span<const std::string_view> args);

// The command once parsed (the device is opened here). Exit codes: 0, 1 (bad data, I/O error,
// full disk, interrupted, --verify beyond the bound), 2 (bad usage, OUT naming IN, a
// conversion that would lose data).
ExitCode runTransformFile(const TransformFileOptions& options, const StreamFds& fds);

// The whole command: parse, --help, run.
ExitCode transformCommand(std::span<const std::string_view> args, const StreamFds& fds);

std::string_view transformHelp();

}  // namespace vqm::cli
