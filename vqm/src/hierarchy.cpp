#include "vqm/hierarchy.hpp"

#include <algorithm>
#include <limits>
#include <string>

namespace vqm {

Status checkParent(std::size_t joint, std::int32_t parent, std::size_t joints) {
    if (parent >= -1 && static_cast<std::int64_t>(parent) < static_cast<std::int64_t>(joints))
        return {};
    return makeError(Errc::index_out_of_range, "joint " + std::to_string(joint) + " has parent " +
                                                   std::to_string(parent) + ", outside [-1, " +
                                                   std::to_string(joints) + ")");
}

Result<HierarchyLevels> analyzeHierarchy(std::span<const std::int32_t> parents) {
    if (parents.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
        return makeError(Errc::invalid_argument, "hierarchy has more than 2^31-1 joints");
    const auto n = static_cast<std::uint32_t>(parents.size());
    for (std::uint32_t j = 0; j < n; ++j) {
        const std::int32_t p = parents[j];
        if (auto s = checkParent(j, p, n); !s) return s.error();
        if (p == static_cast<std::int32_t>(j))
            return makeError(Errc::hierarchy_cycle,
                             "joint " + std::to_string(j) + " is its own parent");
    }

    // Depth by walking up to the nearest joint whose depth is known. Each joint is put on a
    // path once, so the whole pass is O(n). state: 0 unseen, 1 on the current path, 2 done.
    HierarchyLevels out;
    out.depth.assign(n, 0);
    std::vector<std::uint8_t> state(n, 0);
    std::vector<std::uint32_t> path;
    for (std::uint32_t start = 0; start < n; ++start) {
        if (state[start] == 2) continue;
        path.clear();
        std::uint32_t j = start;
        std::uint32_t base = 0;  // depth of the first finished ancestor above the path, plus one
        while (true) {
            if (state[j] == 1)
                return makeError(Errc::hierarchy_cycle,
                                 "parent array has a cycle through joint " + std::to_string(j));
            if (state[j] == 2) {
                base = out.depth[j] + 1;
                break;
            }
            state[j] = 1;
            path.push_back(j);
            const std::int32_t p = parents[j];
            if (p < 0) break;
            j = static_cast<std::uint32_t>(p);
        }
        // path runs from `start` up towards the root; the last entry is deepest-known + 1.
        for (std::size_t k = path.size(); k-- > 0;) {
            const std::uint32_t joint = path[k];
            out.depth[joint] = base + static_cast<std::uint32_t>(path.size() - 1 - k);
            state[joint] = 2;
        }
    }

    // Counting sort by depth; stable, so joints of one level keep their index order.
    std::uint32_t levels = 0;
    for (std::uint32_t d : out.depth) levels = std::max(levels, d + 1);
    out.levelStart.assign(static_cast<std::size_t>(levels) + 1, 0);
    for (std::uint32_t d : out.depth) ++out.levelStart[d + 1];
    for (std::uint32_t l = 0; l < levels; ++l) out.levelStart[l + 1] += out.levelStart[l];
    out.order.resize(n);
    std::vector<std::uint32_t> cursor(out.levelStart.begin(),
                                      out.levelStart.end() - (levels ? 1 : 0));
    for (std::uint32_t j = 0; j < n; ++j) out.order[cursor[out.depth[j]]++] = j;
    return out;
}

}  // namespace vqm
