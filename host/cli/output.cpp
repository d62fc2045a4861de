// What every command writes: error lines, texts on standard output (commands.hpp).
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>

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

Status writeFileAtomically(const std::string& out,
                           const std::function<Status(int fd, const std::string& path)>& write) {
    const std::size_t slash = out.rfind('/');
    std::string tmpl = (slash == std::string::npos ? std::string() : out.substr(0, slash + 1)) +
                       "." + (slash == std::string::npos ? out : out.substr(slash + 1)) +
                       ".vqm-XXXXXX";
    const int fd = ::mkstemp(tmpl.data());
    if (fd < 0)
        return makeError(
            Errc::io, out + ": cannot create a temporary file beside it: " + std::strerror(errno));
    const mode_t mask = ::umask(0);
    ::umask(mask);
    (void)::fchmod(fd, 0666 & ~mask);
    if (auto s = write(fd, tmpl); !s) {
        ::close(fd);
        ::unlink(tmpl.c_str());
        return s;
    }
    if (::close(fd) != 0 || ::rename(tmpl.c_str(), out.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        ::unlink(tmpl.c_str());
        return makeError(Errc::io, out + ": write failed: " + why);
    }
    return {};
}

}  // namespace vqm::cli
