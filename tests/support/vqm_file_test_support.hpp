// File helpers shared by the tests that read and write point files. Tests only.
#pragma once

#include <ftw.h>
#include <sys/stat.h>

#include <cerrno>  // program_invocation_short_name (glibc)
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

namespace vqm::test {

// A private directory under /tmp for this test process, removed with everything in it when the
// process ends (large files live here). `prefix` names it, e.g. "vqm_io_ply".
inline const std::string& tempDir(const char* prefix) {
    static const std::string dir = [prefix] {
        std::string templ = std::string("/tmp/") + prefix + "_XXXXXX";
        const char* made = ::mkdtemp(templ.data());
        if (made == nullptr) std::abort();  // nowhere to work: every file test would fail
        static const std::string removeAtExit = made;
        std::atexit([] {
            ::nftw(
                removeAtExit.c_str(),
                [](const char* path, const struct stat*, int, FTW*) { return ::remove(path); }, 16,
                FTW_DEPTH | FTW_PHYS);
        });
        return removeAtExit;
    }();
    return dir;
}

// A path named `name` in this test program's tempDir ("vqm_" and the program's name: e.g.
// /tmp/vqm_test_io_las_XXXXXX/name).
inline std::string tempPath(const std::string& name) {
    static const std::string prefix = std::string("vqm_") + program_invocation_short_name;
    return tempDir(prefix.c_str()) + "/" + name;
}

// The whole file, or an empty string when it cannot be opened.
inline std::string readBytes(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (f == nullptr) return {};
    std::string s;
    char buf[1 << 16];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, n);
    std::fclose(f);
    return s;
}

inline void writeBytes(const std::string& path, const std::string& bytes) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr) << path;
    ASSERT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size()) << path;
    std::fclose(f);
}

}  // namespace vqm::test
