// Fuzzes the parent-array validation (vqm::analyzeHierarchy). The input is a parent array of
// little-endian int16 (so that -1 and small in-range indices are common). Invariant: the result
// agrees with a naive check (every index -1 or in range, no joint its own ancestor), and a valid
// array's levels are consistent with its parents: `order` is a permutation, levelStart runs from
// 0 to n, every joint of level d has depth d, a root depth 0 and every other joint its parent's
// depth + 1, and a parent comes before its children in `order`.
#include <cstring>
#include <vector>

#include "fuzz_support.hpp"
#include "vqm/hierarchy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace vqm;
    using namespace vqm::fuzz;
    std::vector<std::int32_t> parents(size / 2);
    for (std::size_t i = 0; i < parents.size(); ++i) {
        std::int16_t v;
        std::memcpy(&v, data + 2 * i, 2);
        parents[i] = v;
    }
    const std::size_t n = parents.size();

    // Naive: in range, and following parents from any joint ends within n steps.
    bool inRange = true, acyclic = true;
    for (std::int32_t p : parents) inRange = inRange && p >= -1 && p < static_cast<std::int32_t>(n);
    if (inRange)
        for (std::size_t j = 0; j < n && acyclic; ++j) {
            std::int32_t k = static_cast<std::int32_t>(j);
            std::size_t steps = 0;
            while (k >= 0 && steps <= n) {
                k = parents[static_cast<std::size_t>(k)];
                ++steps;
            }
            acyclic = k < 0;
        }

    auto levels = analyzeHierarchy(parents);
    check(bool(levels) == (inRange && acyclic), "analyzeHierarchy disagrees with the naive check",
          levels ? "accepted" : levels.error().message);
    if (!levels) {
        check(!levels.error().message.empty(), "an error without a message");
        return 0;
    }
    const HierarchyLevels& h = *levels;
    check(h.jointCount() == n && h.order.size() == n, "sizes");
    check(n == 0 ||
              (h.levelStart.size() >= 2 && h.levelStart.front() == 0 && h.levelStart.back() == n),
          "levelStart does not run from 0 to n");
    std::vector<std::size_t> position(n, SIZE_MAX);
    for (std::size_t i = 0; i < n; ++i) {
        check(h.order[i] < n && position[h.order[i]] == SIZE_MAX, "order is not a permutation");
        position[h.order[i]] = i;
    }
    for (std::size_t d = 0; d < h.levelCount(); ++d) {
        check(h.levelStart[d] < h.levelStart[d + 1], "an empty or reversed level");
        for (std::uint32_t i = h.levelStart[d]; i < h.levelStart[d + 1]; ++i)
            check(h.depth[h.order[i]] == d, "a joint in the wrong level");
    }
    for (std::size_t j = 0; j < n; ++j) {
        const std::int32_t p = parents[j];
        if (p < 0) {
            check(h.depth[j] == 0, "a root with depth");
        } else {
            const auto pj = static_cast<std::size_t>(p);
            check(h.depth[j] == h.depth[pj] + 1, "depth is not the parent's + 1");
            check(position[pj] < position[j], "a parent after its child in order");
        }
    }
    return 0;
}
