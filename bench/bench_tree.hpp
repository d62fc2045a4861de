// The hierarchy every benchmark measures: 10,000 instances of one random 64-joint tree, so that
// the CPU, native and GPU rows (bench_cpu.cpp, bench_gpu.cpp) time the same work. Benchmarks only.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "vqm/hierarchy.hpp"
#include "vqm/vqm.hpp"

namespace vqm::bench {

inline constexpr std::size_t kTreeInstances = 10000;
inline constexpr std::size_t kTreeJoints = 64;

struct BenchTree {
    std::vector<std::int32_t> parents;
    HierarchyLevels levels;
    std::vector<VQM> locals;  // kTreeInstances * kTreeJoints, instance-major

    BenchTree() {
        std::mt19937 gen(777);
        std::uniform_real_distribution<double> u(0, 1);
        // A random tree, parents before children, then shuffled so that the order is not the
        // levels' (breadth-first), as a loaded skeleton would be in no particular order.
        std::vector<std::int32_t> topo(kTreeJoints);
        for (std::size_t k = 0; k < kTreeJoints; ++k)
            topo[k] = k == 0 ? -1
                             : static_cast<std::int32_t>(
                                   std::uniform_int_distribution<std::size_t>(0, k - 1)(gen));
        std::vector<std::int32_t> perm(kTreeJoints);
        std::iota(perm.begin(), perm.end(), 0);
        std::shuffle(perm.begin() + 1, perm.end(), gen);
        parents.assign(kTreeJoints, -1);
        for (std::size_t k = 0; k < kTreeJoints; ++k)
            parents[perm[k]] = topo[k] < 0 ? -1 : perm[topo[k]];
        levels = analyzeHierarchy(parents).value();
        locals.resize(kTreeInstances * kTreeJoints);
        for (auto& l : locals) {
            const Vec3<double> axis(u(gen) - 0.5, u(gen) - 0.5, u(gen) - 0.5 + 1e-3);
            const auto q = quatAxisAngle(axis, 6.0 * u(gen)).value();
            Mat3<double> M = diagonal(Vec3<double>(0.7 + u(gen), 0.7 + u(gen), 0.7 + u(gen)));
            M[1][0] = 0.2 * (u(gen) - 0.5);
            l = VQMd(Vec3<double>(u(gen), u(gen), u(gen)), q, M).cast<float>();
        }
    }
};

}  // namespace vqm::bench
