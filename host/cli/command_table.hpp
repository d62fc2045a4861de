// The table of vqm's commands: runVqm() dispatches from it, `vqm help NAME` and `vqm NAME
// --help` print its help, and `vqm --help` lists its usage lines and summaries. A new command is
// one file with its run() and help(), and one row here (command_table.cpp).
#pragma once

#include <span>
#include <string_view>

#include "commands.hpp"

namespace vqm::cli {

struct Command {
    std::string_view name;     // "apply"
    std::string_view usage;    // its lines of vqm --help's Usage block, '\n' between them
    std::string_view summary;  // its entry in vqm --help's Commands list, '\n' between lines
    std::string_view (*help)();
    // The arguments after the command's name; the exit code.
    ExitCode (*run)(std::span<const std::string_view> args, const StreamFds& fds);
};

// Every command, in the order vqm --help lists them.
std::span<const Command> commandTable();

// The row named `name`, or null.
const Command* findCommand(std::string_view name);

}  // namespace vqm::cli
