// Runs vqm commands in process for the CLI tests: standard input, output and error through
// temporary files. Tests only.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"

namespace vqm::test {

// An anonymous temporary file (tmpfile), optionally holding `contents`, positioned at its start.
class TempFile {
  public:
    explicit TempFile(std::string_view contents = {}) : f_(std::tmpfile()) {
        if (f_ == nullptr) throw std::runtime_error("tmpfile failed");
        if (!contents.empty()) std::fwrite(contents.data(), 1, contents.size(), f_);
        std::fflush(f_);
        rewind();
    }
    ~TempFile() { std::fclose(f_); }
    TempFile(const TempFile&) = delete;
    TempFile& operator=(const TempFile&) = delete;

    int fd() const { return fileno(f_); }
    void rewind() const { ::lseek(fd(), 0, SEEK_SET); }
    std::string contents() const {
        std::string s;
        char buf[65536];
        rewind();
        for (ssize_t n; (n = ::read(fd(), buf, sizeof buf)) > 0;)
            s.append(buf, static_cast<std::size_t>(n));
        return s;
    }

  private:
    std::FILE* f_;
};

struct ToolRun {
    cli::ExitCode code;
    std::string out, err;
};

// `vqm ARGS` (argv[1..]) with `input` on standard input.
inline ToolRun runTool(const std::vector<std::string_view>& args, std::string_view input = {}) {
    TempFile in(input), out, err;
    const cli::ExitCode code = cli::runVqm(args, cli::StreamFds{in.fd(), out.fd(), err.fd()});
    return {code, out.contents(), err.contents()};
}

}  // namespace vqm::test
