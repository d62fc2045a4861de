// The vqm command-line tool. Everything but argv handling lives in vqm_cli_commands, so that
// tests run the same code in process.
#include <string_view>
#include <vector>

#include "commands.hpp"

int main(int argc, char** argv) {
    const std::vector<std::string_view> args(argv + (argc > 0 ? 1 : 0), argv + argc);
    return static_cast<int>(vqm::cli::runVqm(args, vqm::cli::StreamFds{}));
}
