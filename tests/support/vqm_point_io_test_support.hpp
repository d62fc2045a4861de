// A point file through vqm_io's reader and writer in process, as `vqm transform` drives them
// (elements before the points, the points in batches, the elements after them), with a hook on
// each batch and one on the output layout. Tests only.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <functional>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "vqm/io/point_file.hpp"
#include "vqm_file_test_support.hpp"

namespace vqm::test {

struct CopyHooks {
    std::size_t batchPoints = 1000;
    std::optional<io::FileSpec> outSpec;                   // else by OUT's extension
    std::function<Status(io::PointLayout& out)> prepare;   // before the writer opens
    std::function<void(io::PointBatch& batch)> transform;  // on every batch
};

// Reads IN and writes OUT. Returns the output layout.
inline Result<io::PointLayout> copyPointFile(const std::string& in, const std::string& out,
                                             const CopyHooks& hooks = {}) {
    struct Fd {
        int fd;
        ~Fd() {
            if (fd >= 0) ::close(fd);
        }
    };
    Fd inFd{::open(in.c_str(), O_RDONLY)};
    if (inFd.fd < 0) return makeError(Errc::io, in + ": cannot open");
    auto inSpec = io::specFromPath(in);
    if (!inSpec) return inSpec.error();
    auto outSpec = hooks.outSpec ? Result<io::FileSpec>(*hooks.outSpec) : io::specFromPath(out);
    if (!outSpec) return outSpec.error();
    auto reader = io::openPointReader(inFd.fd, in, *inSpec);
    if (!reader) return reader.error();
    const io::PointLayout& inLayout = (*reader)->layout();
    auto layout = io::outputLayout(inLayout, *outSpec, inLayout.count, false);
    if (!layout) return layout.error();
    if (hooks.prepare)
        if (auto s = hooks.prepare(*layout); !s) return s.error();
    Fd outFd{::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644)};
    if (outFd.fd < 0) return makeError(Errc::io, out + ": cannot create");
    auto writer = io::openPointWriter(outFd.fd, out, *layout, inLayout);
    if (!writer) return writer.error();
    if (auto s = (*writer)->begin(); !s) return s.error();
    auto copyRecords = [&](std::size_t e) -> Status {
        std::vector<unsigned char> buf;
        while (true) {
            buf.clear();
            std::size_t got = 0;
            if (auto s = (*reader)->readRecords(e, buf, 4096, got); !s) return s;
            if (got == 0) return {};
            if (auto s = (*writer)->writeRecords(e, buf, got); !s) return s;
        }
    };
    for (std::size_t e = 0; e < inLayout.vertexElement && !inLayout.elements.empty(); ++e)
        if (auto s = copyRecords(e); !s) return s.error();
    std::uint64_t points = 0;
    io::PointBatch b;
    while (!inLayout.count || *inLayout.count != 0) {
        if (auto s = (*reader)->read(b, hooks.batchPoints); !s) return s.error();
        if (hooks.transform) hooks.transform(b);
        if (auto s = (*writer)->write(b, false); !s) return s.error();
        points += b.size();
        if (b.end) break;
    }
    for (std::size_t e = inLayout.vertexElement + 1; e < inLayout.elements.size(); ++e)
        if (auto s = copyRecords(e); !s) return s.error();
    if (auto s = (*reader)->finish(); !s) return s.error();
    if (auto s = (*writer)->finish(points); !s) return s.error();
    return *layout;
}

// Opens IN (LAS, PCD, raw or XYZ: no other elements) and reads every point; the first error (of the
// header or of the data) or the points in one batch.
inline Result<io::PointBatch> readAllPoints(const std::string& in,
                                            io::PointLayout* layout = nullptr) {
    const int fd = ::open(in.c_str(), O_RDONLY);
    if (fd < 0) return makeError(Errc::io, in + ": cannot open");
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    auto spec = io::specFromPath(in);
    if (!spec) return spec.error();
    auto r = io::openPointReader(fd, in, *spec);
    if (!r) return r.error();
    if (layout) *layout = (*r)->layout();
    io::PointBatch all, b;
    while (!(*r)->layout().count || *(*r)->layout().count != 0) {
        if (auto s = (*r)->read(b, 777); !s) return s.error();
        const std::size_t base = all.extra.size();
        all.xyz.insert(all.xyz.end(), b.xyz.begin(), b.xyz.end());
        all.normals.insert(all.normals.end(), b.normals.begin(), b.normals.end());
        all.extra.insert(all.extra.end(), b.extra.begin(), b.extra.end());
        for (auto e : b.extraEnd) all.extraEnd.push_back(base + e);
        if (b.end) break;
    }
    if ((*r)->layout().format == io::FileFormat::las) {  // the bytes after the points
        std::vector<unsigned char> tail;
        std::size_t got = 0;
        do {
            tail.clear();
            if (auto s = (*r)->readRecords(1, tail, 65536, got); !s) return s.error();
        } while (got != 0);
    }
    if (auto s = (*r)->finish(); !s) return s.error();
    return all;
}

// A reader open on `path`, read as `format` (a specFromName name), and its file descriptor,
// closed with it.
struct OpenedReader {
    OpenedReader(const std::string& path, const char* format)
        : fd(::open(path.c_str(), O_RDONLY)),
          reader(io::openPointReader(fd, path, *io::specFromName(format))) {}
    ~OpenedReader() {
        if (fd >= 0) ::close(fd);
    }
    OpenedReader(const OpenedReader&) = delete;
    OpenedReader& operator=(const OpenedReader&) = delete;
    int fd;
    Result<std::unique_ptr<io::PointReader>> reader;
};

// Reads one batch of up to 1000 points of `extraBytes` extras each into b, which must stop
// early, at the first point that takes the batch's extras to kMaxBatchExtraBytes.
inline void expectBatchEndsAtTheExtrasBound(io::PointReader& r, std::size_t extraBytes,
                                            io::PointBatch& b) {
    ASSERT_TRUE(r.read(b, 1000).ok());
    EXPECT_FALSE(b.end);
    EXPECT_EQ(b.size(), io::kMaxBatchExtraBytes / extraBytes + 1);
    EXPECT_EQ(b.extraEnd.size(), b.size());
    EXPECT_GE(b.extra.size(), io::kMaxBatchExtraBytes);
}

// Expects `bytes`, written to `path` (its extension names the format), to be refused on opening or
// reading (readAllPoints) with a message that names the file and contains `want`; `what` names
// the case in a failure.
inline void expectReadRefused(const std::string& path, const std::string& bytes,
                              const std::string& want, const std::string& what) {
    writeBytes(path, bytes);
    auto r = readAllPoints(path);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(want), std::string::npos) << what << ": " << r.error().message;
}

// The standard output of `python3 SCRIPT FILE` (the independent checkers in
// tests/data/validate/), with "exit N" appended when it fails.
inline std::string runChecker(const std::string& script, const std::string& file) {
    const std::string cmd = "python3 '" + script + "' '" + file + "' 2>&1";
    std::FILE* p = ::popen(cmd.c_str(), "r");
    if (p == nullptr) return "popen failed";
    std::string out;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
    const int rc = ::pclose(p);
    if (rc != 0) out += "\nexit " + std::to_string(rc);
    return out;
}

}  // namespace vqm::test
