// The point-file invariant shared by the PLY, XYZ and raw harnesses: read a whole file (every
// element, in file order), and when it parses, write it in a given format and read that back:
// the same points, normals, per-point values and other elements. PLY, XYZ, raw, LAS and PCD.
// Fuzzing only.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "vqm/io/point_file.hpp"

namespace vqm::fuzz {

// Everything a reader gave, batch boundaries removed.
struct PointData {
    io::PointLayout layout;
    std::vector<double> xyz, normals;
    std::vector<float> xyzFloat;
    std::vector<unsigned char> extra;
    std::vector<std::size_t> extraEnd;
    std::vector<std::vector<unsigned char>> records;  // per element; the vertex element's empty
    std::vector<std::size_t> recordCounts;
    std::uint64_t points = 0;
};

// Small batches, so that a batch boundary falls inside the small inputs of the fuzzer too.
inline constexpr std::size_t kFuzzBatch = 7;
// A header may claim 2^60 points; the fuzzer's input is at most a few KiB, so a reader that
// gives more points than this for it is broken.
inline constexpr std::uint64_t kMaxFuzzPoints = std::uint64_t(1) << 22;

// Reads every point and record of the file on fd; nullopt when it does not parse (any error is
// fine: the readers need only fail cleanly).
inline std::optional<PointData> readAll(int fd, io::FileSpec spec, bool floats = false) {
    auto reader = io::openPointReader(fd, "fuzz-input", spec);
    if (!reader) return std::nullopt;
    io::PointReader& r = **reader;
    PointData d;
    d.layout = r.layout();
    if (floats) check(r.readFloat() == (spec.format == io::FileFormat::f32), "readFloat");
    // PLY and LAS list their elements (LAS: the point records, then the bytes after them).
    const bool multi = !d.layout.elements.empty();
    const std::size_t elements = multi ? d.layout.elements.size() : 1;
    d.records.resize(elements);
    d.recordCounts.assign(elements, 0);
    for (std::size_t e = 0; e < elements; ++e) {
        if (!multi || e == d.layout.vertexElement) {
            io::PointBatch b;
            do {
                if (auto s = r.read(b, kFuzzBatch); !s) return std::nullopt;
                check(b.size() <= kFuzzBatch, "a batch larger than asked for");
                check(b.normals.size() == (d.layout.normals ? 3 * b.size() : 0), "normals size");
                check(b.extraEnd.empty() || b.extraEnd.size() == b.size(), "extraEnd size");
                const std::size_t base = d.extra.size();
                for (std::size_t i = 0; i < b.extraEnd.size(); ++i) {
                    check(b.extraEnd[i] <= b.extra.size() &&
                              (i == 0 || b.extraEnd[i - 1] <= b.extraEnd[i]),
                          "extraEnd out of order");
                    d.extraEnd.push_back(base + b.extraEnd[i]);
                }
                if (!b.extraEnd.empty())
                    check(b.extraEnd.back() == b.extra.size(), "extras beyond the last point");
                d.xyz.insert(d.xyz.end(), b.xyz.begin(), b.xyz.end());
                d.xyzFloat.insert(d.xyzFloat.end(), b.xyzFloat.begin(), b.xyzFloat.end());
                d.normals.insert(d.normals.end(), b.normals.begin(), b.normals.end());
                d.extra.insert(d.extra.end(), b.extra.begin(), b.extra.end());
                d.points += b.size();
                check(d.points <= kMaxFuzzPoints, "more points than a small input can hold");
                if (b.size() == 0 && !b.end) {
                    // A reader must make progress or say it has ended.
                    fail("an empty batch without end");
                }
            } while (!b.end);
            if (d.layout.count)
                check(d.points == *d.layout.count, "points read differ from the header's count",
                      std::to_string(d.points) + " vs " + std::to_string(*d.layout.count));
        } else {
            const std::uint64_t count = d.layout.elements[e].count;
            for (std::uint64_t done = 0; done < count;) {
                std::size_t got = 0;
                if (auto s = r.readRecords(e, d.records[e], kFuzzBatch, got); !s)
                    return std::nullopt;
                check(got > 0 && got <= kFuzzBatch, "readRecords made no progress");
                done += got;
                d.recordCounts[e] += got;
                check(d.recordCounts[e] <= kMaxFuzzPoints, "more records than the input holds");
            }
        }
    }
    if (auto s = r.finish(); !s) return std::nullopt;
    return d;
}

// The fuzzer's input (`size` bytes at data) read as readAll reads a file.
inline std::optional<PointData> readInput(const std::uint8_t* data, std::size_t size,
                                          io::FileSpec spec, bool floats = false) {
    MemFile in(data, size);
    return readAll(in.fd(), spec, floats);
}

// Writes d as `out` (one batch per kFuzzBatch points) into a new memory file.
inline std::unique_ptr<MemFile> writeAll(const PointData& d, io::FileSpec out) {
    auto layout = io::outputLayout(d.layout, out, std::nullopt, false);
    if (!layout) return nullptr;  // a conversion that would lose data is refused: fine
    auto file = std::make_unique<MemFile>();
    auto writer = io::openPointWriter(file->fd(), "fuzz-output", *layout, d.layout);
    check(bool(writer), "openPointWriter failed on a parsed layout",
          writer ? std::string() : writer.error().message);
    io::PointWriter& w = **writer;
    check(bool(w.begin()), "begin failed");
    const std::size_t elements = d.records.size();
    for (std::size_t e = 0; e < elements; ++e) {
        if (!d.layout.elements.empty() && e != d.layout.vertexElement) {
            if (layout->format == d.layout.format && d.recordCounts[e] != 0) {
                auto s = w.writeRecords(e, d.records[e], d.recordCounts[e]);
                check(bool(s), "writeRecords failed", s ? "" : s.error().message);
            }
            continue;
        }
        for (std::uint64_t at = 0; at < d.points; at += kFuzzBatch) {
            const std::size_t n =
                static_cast<std::size_t>(std::min<std::uint64_t>(kFuzzBatch, d.points - at));
            io::PointBatch b;
            if (!d.xyzFloat.empty())
                b.xyzFloat.assign(d.xyzFloat.begin() + 3 * at, d.xyzFloat.begin() + 3 * (at + n));
            else
                b.xyz.assign(d.xyz.begin() + 3 * at, d.xyz.begin() + 3 * (at + n));
            if (!d.normals.empty())
                b.normals.assign(d.normals.begin() + 3 * at, d.normals.begin() + 3 * (at + n));
            if (!d.extraEnd.empty()) {
                const std::size_t from = at == 0 ? 0 : d.extraEnd[at - 1];
                b.extra.assign(d.extra.begin() + from, d.extra.begin() + d.extraEnd[at + n - 1]);
                for (std::size_t i = 0; i < n; ++i) b.extraEnd.push_back(d.extraEnd[at + i] - from);
            }
            auto s = w.write(b, false);
            check(bool(s), "write failed", s ? "" : s.error().message);
        }
    }
    auto s = w.finish(d.points);
    check(bool(s), "finish failed", s ? "" : s.error().message);
    file->rewind();
    return file;
}

inline void checkSameCoordinates(const std::vector<double>& a, const std::vector<double>& b,
                                 const char* what) {
    check(a.size() == b.size(), what,
          "count " + std::to_string(a.size()) + " vs " + std::to_string(b.size()));
    for (std::size_t i = 0; i < a.size(); ++i)
        if (!sameValue(a[i], b[i]))
            fail(what, "value " + std::to_string(i) + ": " + std::to_string(a[i]) + " vs " +
                           std::to_string(b[i]));
}

}  // namespace vqm::fuzz
