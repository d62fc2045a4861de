// The copy bandwidth of a Vulkan device, vkCmdCopyBuffer between two device-local buffers: the
// roofline against which `vqm bench` (host/cli/bench_command.cpp) puts the point transform.
// Built into the vqm tool when it has Vulkan; no Google Benchmark needed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "vqm/gpu/context.hpp"
#include "vqm/result.hpp"

namespace vqm::bench {

struct DeviceCopyTimes {
    std::uint64_t bytes = 0;      // copied by one run (read once and written once)
    bool kernel = false;          // true: GPU timestamps around the copy; false: host wall time
    std::vector<double> seconds;  // one per timed run
};

// Fills a device buffer of `bytes` bytes once, then copies it into another `warmups` times
// untimed and `repetitions` times timed. Fails with the first failing Vulkan step.
Result<DeviceCopyTimes> timeDeviceCopy(gpu::Context& ctx, std::uint64_t bytes, std::size_t warmups,
                                       std::size_t repetitions);

}  // namespace vqm::bench
