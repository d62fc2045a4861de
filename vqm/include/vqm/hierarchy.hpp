// Joint hierarchies given as parent arrays: parents[j] is the index of j's parent, or -1 for a
// root. Any order is accepted (a parent may come after its child); analyzeHierarchy() checks the
// array once and finds an order in which every parent precedes its children, grouped by depth.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "vqm/result.hpp"

namespace vqm {

struct HierarchyLevels {
    // Joint indices, parents before children: level 0 (the roots) first, then depth 1, ...
    std::vector<std::uint32_t> order;
    // order[levelStart[d] .. levelStart[d + 1]) are the joints at depth d; size levelCount() + 1.
    std::vector<std::uint32_t> levelStart;
    // depth[j]: number of ancestors of joint j (0 for a root).
    std::vector<std::uint32_t> depth;

    std::size_t jointCount() const { return depth.size(); }
    std::size_t levelCount() const { return levelStart.empty() ? 0 : levelStart.size() - 1; }
};

// Validates a parent array (every entry -1 or in [0, size), no joint its own ancestor) and
// derives its levels. O(n) time and memory. Errors: index_out_of_range, hierarchy_cycle (a
// self-parent is a cycle of length 1), invalid_argument for more than INT32_MAX joints.
Result<HierarchyLevels> analyzeHierarchy(std::span<const std::int32_t> parents);

// Ok when `parent` is -1 or in [0, joints); otherwise index_out_of_range, with a message that
// names the joint, its parent and the range.
Status checkParent(std::size_t joint, std::int32_t parent, std::size_t joints);

}  // namespace vqm
