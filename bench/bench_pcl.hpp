// PCL's transformPointCloud as a peer of the native path in vqm_bench_cpu (bench_pcl.cpp, built
// where CMake finds PCL's common component; see bench/cpu.cmake).
#pragma once

#include <cstdint>
#include <span>

#include "vqm/native.hpp"

namespace vqm::bench {

// Registers pcl_transform/{copy_all,xyz_only}/<size>M/threads:<t> for every size (points) and
// thread count, dispatching on `pool`.
void registerPclBenchmarks(std::span<const std::int64_t> sizes,
                           std::span<const std::int64_t> threadCounts,
                           vqm::native::ThreadPool& pool);

}  // namespace vqm::bench
