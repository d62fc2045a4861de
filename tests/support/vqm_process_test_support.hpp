// Running another program from a test: a shell command line, its exit status and its output
// (stdout and stderr together). Tests only.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace vqm::test {

struct CommandRun {
    int code = -1;  // the exit status, or -1 when the command could not run or was killed
    std::string out;
};

// Runs `command` with /bin/sh, stderr joined to stdout.
inline CommandRun runCommand(const std::string& command) {
    CommandRun r;
    FILE* p = ::popen((command + " 2>&1").c_str(), "r");
    if (p == nullptr) return r;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
    const int status = ::pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

}  // namespace vqm::test
