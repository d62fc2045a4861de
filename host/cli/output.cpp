// What every command writes: error lines, texts on standard output (commands.hpp).
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "commands.hpp"

namespace vqm::cli {

bool writeAll(int fd, std::string_view text) {
    while (!text.empty()) {
        const ssize_t n = ::write(fd, text.data(), text.size());
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        text.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
}

ExitCode writeText(const StreamFds& fds, std::string_view text) {
    if (writeAll(fds.out, text)) return ExitCode::success;
    reportError(fds.err, std::string("standard output: write failed: ") + std::strerror(errno));
    return ExitCode::failure;
}

void reportError(int fd, std::string_view message) {
    std::string line = "vqm: ";
    line += message;
    line += '\n';
    (void)writeAll(fd, line);  // if standard error fails, nothing is left to tell
}

}  // namespace vqm::cli
