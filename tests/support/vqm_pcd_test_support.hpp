// Generated PCD files: every field type and count, normals, NaN points, organised clouds. Tests
// only.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

namespace vqm::test {

struct PcdSpec {
    std::string data = "binary";  // ascii, binary (binary_compressed: write one with vqm_io)
    std::uint64_t width = 60, height = 1;
    bool version = true;    // VERSION and VIEWPOINT lines (v0.7); false: a v.5 header
    bool doubles = false;   // x y z F8
    unsigned nanEvery = 0;  // every k-th point NaN x y z
    unsigned seed = 1;
};

// Fields: x y z, rgb U4, normal_x normal_y normal_z F4, curvature F4, label U2, stamp I8,
// hist F4 x5, _ U1 x3 (padding), tag I1. Returns the file's bytes.
inline std::string makePcd(const PcdSpec& s) {
    std::mt19937 rng(s.seed);
    std::uniform_real_distribution<float> d(-5.0f, 5.0f);
    const char* c = s.doubles ? "8" : "4";
    std::string h = "# .PCD v0.7 - Point Cloud Data file format\n";
    if (s.version) h += "VERSION 0.7\n";
    h += "FIELDS x y z rgb normal_x normal_y normal_z curvature label stamp hist _ tag\n";
    h += std::string("SIZE ") + c + " " + c + " " + c + " 4 4 4 4 4 2 8 4 1 1\n";
    h += "TYPE F F F U F F F F U I F U I\n";
    h += "COUNT 1 1 1 1 1 1 1 1 1 1 5 3 1\n";
    h += "WIDTH " + std::to_string(s.width) + "\nHEIGHT " + std::to_string(s.height) + "\n";
    if (s.version) h += "VIEWPOINT 0.5 1 2 0.7071068 0 0.7071068 0\n";
    const std::uint64_t n = s.width * s.height;
    h += "POINTS " + std::to_string(n) + "\nDATA " + s.data + "\n";
    std::string body;
    auto bin = [&](const void* p, std::size_t k) { body.append(static_cast<const char*>(p), k); };
    auto txt = [&](const std::string& t) {
        if (!body.empty() && body.back() != '\n') body += ' ';
        body += t;
    };
    const bool ascii = s.data == "ascii";
    auto num = [](double v) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.9g", v);
        return std::string(buf);
    };
    for (std::uint64_t i = 0; i < n; ++i) {
        const bool nan = s.nanEvery != 0 && i % s.nanEvery == 0;
        for (int k = 0; k < 3; ++k) {
            const double v = nan ? std::numeric_limits<double>::quiet_NaN() : double(d(rng));
            if (ascii)
                txt(nan ? "nan" : num(v));
            else if (s.doubles)
                bin(&v, 8);
            else {
                const float f = static_cast<float>(v);
                bin(&f, 4);
            }
        }
        const auto rgb = static_cast<std::uint32_t>(rng());
        float nx = d(rng), ny = d(rng), nz = d(rng);
        const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
        nx /= len, ny /= len, nz /= len;
        const float curv = d(rng);
        const std::uint16_t label = static_cast<std::uint16_t>(rng());
        const std::int64_t stamp = (std::int64_t(rng()) << 31) - std::int64_t(rng());
        float hist[5];
        for (float& x : hist) x = d(rng);
        const unsigned char pad[3] = {1, 2, 3};
        const std::int8_t tag = static_cast<std::int8_t>(rng());
        if (ascii) {
            txt(std::to_string(rgb));
            for (float v : {nx, ny, nz, curv}) txt(num(v));
            txt(std::to_string(label));
            txt(std::to_string(stamp));
            for (float v : hist) txt(num(v));
            for (unsigned char p : pad) txt(std::to_string(p));
            txt(std::to_string(int(tag)));
            body += '\n';
        } else {
            bin(&rgb, 4);
            for (float v : {nx, ny, nz, curv}) bin(&v, 4);
            bin(&label, 2);
            bin(&stamp, 8);
            bin(hist, sizeof hist);
            bin(pad, 3);
            bin(&tag, 1);
        }
    }
    return h + body;
}

}  // namespace vqm::test
