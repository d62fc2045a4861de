// `vqm bench`: throughput of the VQM jobs on this machine's devices (the native CPU path and
// every usable Vulkan device), beside each device's copy bandwidth (the roofline).
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "commands.hpp"

namespace vqm::cli {

struct BenchOptions {
    std::string device = "all";               // all, cpu, gpu, INDEX or NAME (as --device)
    std::size_t size = std::size_t(1) << 20;  // points (and joints) per run
    std::size_t repetitions = 5;
    std::string json;  // --json FILE, empty: none
    bool help = false;
};

// Parses the arguments after "bench". Every error is a usage error.
Result<BenchOptions> parseBenchOptions(std::span<const std::string_view> args);

// `vqm bench [--device D|all] [--size N] [--json FILE] [--repetitions K]`.
ExitCode benchCommand(std::span<const std::string_view> args, const StreamFds& fds);
std::string_view benchHelp();

}  // namespace vqm::cli
