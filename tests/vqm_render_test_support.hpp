// The renderer's tests' reference: a crowd's CPU-skinned triangles rasterised in double under
// a render::Camera, and the comparison of a rendered image's alpha with that silhouette.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/render/camera.hpp"
#include "vqm/render/crowd.hpp"
#include "vqm/render/image.hpp"

namespace vqm::test {

// The silhouette of the crowd's triangles under `camera`, rasterised in double: pixel (i, j) is
// covered when its centre (i + 0.5, j + 0.5) lies inside or on the edge of a triangle. Every
// vertex must lie between the near and far planes (the tests' cameras see everything).
inline std::vector<std::uint8_t> silhouette(const render::Crowd& crowd,
                                            const render::Camera& camera) {
    const std::uint32_t W = camera.size.width, H = camera.size.height;
    std::vector<std::uint8_t> covered(std::size_t(W) * H, 0);
    std::vector<render::Projected> p(crowd.positions.size());
    for (std::size_t v = 0; v < p.size(); ++v) {
        p[v] = render::project(camera, Vec3<double>(crowd.positions[v]));
        EXPECT_TRUE(p[v].w > 0 && p[v].depth >= 0 && p[v].depth <= 1) << "vertex " << v;
    }
    for (std::uint32_t i = 0; i < crowd.instances; ++i)
        for (std::size_t t = 0; t + 2 < crowd.indices.size(); t += 3) {
            const std::size_t base = i * crowd.vertexCount;
            const render::Projected& a = p[base + crowd.indices[t]];
            const render::Projected& b = p[base + crowd.indices[t + 1]];
            const render::Projected& c = p[base + crowd.indices[t + 2]];
            const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
            if (area == 0.0) continue;
            const auto lo = [](double x) {
                return std::max(0.0, std::floor(std::min(x, 1e9) - 0.5));
            };
            const int i0 = int(lo(std::min({a.x, b.x, c.x}))),
                      j0 = int(lo(std::min({a.y, b.y, c.y})));
            const int i1 = int(std::min(double(W) - 1, std::ceil(std::max({a.x, b.x, c.x}))));
            const int j1 = int(std::min(double(H) - 1, std::ceil(std::max({a.y, b.y, c.y}))));
            for (int j = j0; j <= j1; ++j)
                for (int x = i0; x <= i1; ++x) {
                    const double px = x + 0.5, py = j + 0.5;
                    const double e0 = (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
                    const double e1 = (c.x - b.x) * (py - b.y) - (c.y - b.y) * (px - b.x);
                    const double e2 = (a.x - c.x) * (py - c.y) - (a.y - c.y) * (px - c.x);
                    const bool inside = area > 0 ? (e0 >= 0 && e1 >= 0 && e2 >= 0)
                                                 : (e0 <= 0 && e1 <= 0 && e2 <= 0);
                    if (inside) covered[std::size_t(j) * W + std::size_t(x)] = 1;
                }
        }
    return covered;
}

struct Compared {
    std::size_t differing = 0, drawn = 0, otherAlpha = 0;
};

inline Compared compare(const render::Image& image, const std::vector<std::uint8_t>& covered) {
    Compared c;
    for (std::uint32_t j = 0; j < image.height; ++j)
        for (std::uint32_t i = 0; i < image.width; ++i) {
            const std::uint8_t a = image.alpha(i, j);
            if (a != 0 && a != 255) ++c.otherAlpha;
            c.drawn += a != 0;
            c.differing += (a != 0) != (covered[std::size_t(j) * image.width + i] != 0);
        }
    return c;
}

}  // namespace vqm::test
