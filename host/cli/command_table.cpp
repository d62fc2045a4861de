#include "command_table.hpp"

#include <string>

#include "bench_command.hpp"
#include "engines.hpp"
#include "gltf_commands.hpp"
#include "option_table.hpp"
#include "transform_command.hpp"

#ifndef VQM_VERSION
#error "VQM_VERSION must be defined by the build (host/cli/CMakeLists.txt)"
#endif

namespace vqm::cli {
namespace {

constexpr Command kCommands[] = {
    {"apply",
     "vqm apply [TRANSFORM] [--device D] [--precision float|double] [--verify] [--summary]\n"
     "                 < in.xyz > out.xyz",
     "transform \"x y z\" points from standard input to standard output on the native\n"
     "CPU path or a Vulkan device; vqm apply --help says more",
     applyHelp, applyCommand},
    {"transform", "vqm transform IN OUT [TRANSFORM] [--device D] [--verify] [--quiet] ...",
     "transform a point file (PLY, XYZ text, .f32, .f64) into a new file, streamed,\n"
     "keeping every other attribute; vqm transform --help says more",
     transformHelp, transformCommand},
    {"devices", "vqm devices [--device D]",
     "list the Vulkan devices and say which one --device auto chooses, and why", devicesHelp,
     devicesCommand},
    {"bench", "vqm bench [--device D|all] [--size N] [--json FILE] [--repetitions K]",
     "measure VQM throughput on each device beside its copy bandwidth (the\n"
     "roofline); vqm bench --help says more",
     benchHelp, benchCommand},
    {"pose",
     "vqm pose MODEL [--animation NAME|INDEX] [--time S] [--loop] [--skin INDEX] [--device D]",
     "pose a glTF model at an animation time and print its skin's joints as JSON", poseHelp,
     poseCommand},
    {"skin",
     "vqm skin MODEL OUT.ply|OUT.obj [--animation NAME|INDEX] [--time S] [--device D]\n"
     "vqm skin MODEL --instances K [--time-step DT] [--device D]",
     "skin a glTF model's meshes at an animation time into a PLY or OBJ file, or many\n"
     "instances on the device with a throughput report",
     skinHelp, skinCommand},
    {"render",
     "vqm render MODEL OUT.png [--animation NAME|INDEX] [--time S] [--instances K] [--size WxH]\n"
     "                 [--view EX,EY,EZ,TX,TY,TZ] [--fov DEG] [--frames F] [--device D] ...",
     "render K skinned instances of a glTF model into an RGBA PNG on a Vulkan device;\n"
     "vqm render --help says more",
     renderHelp, renderCommand},
};

constexpr std::string_view kVqmIntro =
    "vqm: VQM transforms T = [v, q, M] (a translation, a unit quaternion and a 3x3 scale/shear\n"
    "matrix), applied as T(r) = q (M r) q^-1 + v.\n\n";

// The Usage block: every command's lines, then --help/--version and the help topics. A line
// that starts with a space continues the one before it as it is.
std::string usageBlock() {
    std::string out, topics;
    const auto line = [&](std::string_view text) {
        const bool continued = !text.empty() && text[0] == ' ';
        out += (continued ? "" : out.empty() ? "Usage: " : "       ") + std::string(text) + "\n";
    };
    for (const Command& c : kCommands) {
        for (std::string_view u = c.usage; !u.empty();) {
            const std::size_t nl = u.find('\n');
            line(u.substr(0, nl));
            u = nl == std::string_view::npos ? std::string_view() : u.substr(nl + 1);
        }
        topics += (topics.empty() ? "" : " | ") + std::string(c.name);
    }
    line("vqm --help | --version");
    line("vqm help " + topics);
    return out;
}

// The Commands list, as option rows: the name, then the summary at column 13.
std::string commandList() {
    std::vector<OptionSpec> rows;
    for (const Command& c : kCommands) rows.push_back(helpRow(c.name, c.summary));
    return "Commands:\n" + formatOptions(rows, 13);
}

std::string_view vqmVersionLine() {
    static const std::string text = "vqm " + std::string(vqmVersion()) + "\n";
    return text;
}

ExitCode unknownCommand(std::string_view command, const StreamFds& fds) {
    if (looksLikeOption(command))
        reportError(fds.err, "unknown option '" + printable(command) + "' (see vqm --help)");
    else
        reportError(fds.err, "unknown command '" + printable(command) + "' (see vqm --help)");
    return ExitCode::usage;
}

}  // namespace

std::span<const Command> commandTable() {
    return kCommands;
}

const Command* findCommand(std::string_view name) {
    for (const Command& c : kCommands)
        if (c.name == name) return &c;
    return nullptr;
}

std::string_view vqmHelp() {
    static const std::string text = std::string(kVqmIntro) + usageBlock() + "\n" + commandList() +
                                    "\n" + std::string(deviceOptionHelp()) + "\n" +
                                    std::string(transformOptionsHelp()) +
                                    std::string(applyExample());
    return text;
}

std::string_view vqmVersion() {
    return VQM_VERSION;
}

ExitCode runVqm(std::span<const std::string_view> args, const StreamFds& fds) {
    try {
        if (args.empty()) {
            reportError(fds.err,
                        "no command given (usage: vqm apply [TRANSFORM] < in.xyz > out.xyz; see "
                        "vqm --help)");
            return ExitCode::usage;
        }
        const std::string_view command = args[0];
        if (command == "-h" || command == "--help" || command == "help") {
            const Command* topic =
                command == "help" && args.size() > 1 ? findCommand(args[1]) : nullptr;
            return writeText(fds, topic != nullptr ? topic->help() : vqmHelp());
        }
        if (command == "--version") return writeText(fds, vqmVersionLine());
        if (const Command* c = findCommand(command)) return c->run(args.subspan(1), fds);
        return unknownCommand(command, fds);
    } catch (const std::exception& e) {
        // Nothing in vqm is expected to throw here; std::bad_alloc is the likely one.
        reportError(fds.err, std::string("internal error: ") + e.what());
        return ExitCode::failure;
    }
}

}  // namespace vqm::cli
