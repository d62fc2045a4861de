// Shared by the fuzz harnesses: the input as a file descriptor (the readers take one), and a
// check that ends the process, so that a broken invariant is a crash libFuzzer keeps as its
// crashing input, and a failing test in the replay build. Fuzzing only; never installed.
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

namespace vqm::fuzz {

// A broken invariant: one line on stderr, then abort() (a crash for libFuzzer, a failure for the
// replay test).
[[noreturn]] inline void fail(const char* what, const std::string& detail = {}) {
    std::fprintf(stderr, "vqm fuzz: invariant broken: %s%s%s\n", what, detail.empty() ? "" : ": ",
                 detail.c_str());
    std::abort();
}
inline void check(bool ok, const char* what, const std::string& detail = {}) {
    if (!ok) fail(what, detail);
}

// An anonymous in-memory regular file (memfd) holding `bytes`, positioned at its start. The
// raw readers take their point count from fstat, which a memfd answers like a file.
class MemFile {
  public:
    MemFile() : fd_(::memfd_create("vqm-fuzz", MFD_CLOEXEC)) {
        if (fd_ < 0) fail("memfd_create failed");
    }
    explicit MemFile(const std::uint8_t* data, std::size_t size) : MemFile() {
        for (std::size_t done = 0; done < size;) {
            const ssize_t n = ::write(fd_, data + done, size - done);
            if (n <= 0) fail("memfd write failed");
            done += static_cast<std::size_t>(n);
        }
        rewind();
    }
    ~MemFile() { ::close(fd_); }
    MemFile(const MemFile&) = delete;
    MemFile& operator=(const MemFile&) = delete;
    int fd() const { return fd_; }
    void rewind() const { ::lseek(fd_, 0, SEEK_SET); }
    std::string contents() const {
        std::string s;
        char buf[65536];
        rewind();
        for (ssize_t n; (n = ::pread(fd_, buf, sizeof buf, static_cast<off_t>(s.size()))) > 0;)
            s.append(buf, static_cast<std::size_t>(n));
        rewind();
        return s;
    }

  private:
    int fd_;
};

// Equal, or both NaN (a NaN's payload and sign need not survive text or a float conversion).
inline bool sameValue(double a, double b) {
    return (std::isnan(a) && std::isnan(b)) || a == b;
}

}  // namespace vqm::fuzz
