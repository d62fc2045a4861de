// The one option parser and the one --help formatter of every vqm command: a command declares
// its options as a table of OptionSpec rows (name, value name, default, help text) and a setter
// per row; parseCommandLine() walks the arguments against the table and formatOptions() prints
// the table's rows of --help.
//
// Why a parser of our own and not CLI11 (libcli11-dev): the CLI's help texts and error
// messages are part of its interface (users' scripts and tests/golden pin them byte for byte),
// and CLI11 writes both its own way; and the transform chain (transform_options.hpp) is
// position-dependent (each option belongs to the --then group it falls in) and --matrix takes 16
// values, which CLI11 would collect without their positions. The chain keeps its own consumer,
// offered each argument before the table (CommandSyntax::chain).
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "transform_options.hpp"
#include "vqm/result.hpp"

namespace vqm::cli {

// When a row given twice is refused: before its value is read ("--time given twice" even when
// the second --time lacks a value) or after; or never (a repeatable flag such as --loop).
enum class Repeat { refusedBeforeValue, refusedAfterValue, allowed };

// One option of a command.
struct OptionSpec {
    std::string_view name;          // "--precision"
    std::string_view value;         // the value's name in --help, "float|double"; empty: a flag
    std::string_view defaultValue;  // the default as --help states it; empty when none
    std::string_view help;          // the help text, lines separated by '\n'
    Repeat repeat = Repeat::refusedAfterValue;
    // false: a value that looks like an option is refused ("--x needs a value, got the option
    // '--y'"); true: it is taken as the value (and the setter judges it).
    bool optionAsValue = true;
    std::string_view
        missingValue;        // the message when the value is missing; empty: "NAME needs a value"
    std::string_view label;  // the --help label when not "NAME VALUE"
    int continuation = -1;   // --help: the indent of the help's further lines; -1: the column
    bool hidden = false;     // parsed but not listed in the command's option rows

    // The table's builders: option("--time", "SECONDS", "0", "help").repeat(...) and so on.
    constexpr OptionSpec withRepeat(Repeat r) const {
        return copy([&](OptionSpec& o) { o.repeat = r; });
    }
    constexpr OptionSpec refusingOptionValues() const {
        return copy([](OptionSpec& o) { o.optionAsValue = false; });
    }
    constexpr OptionSpec withMissingValue(std::string_view m) const {
        return copy([&](OptionSpec& o) { o.missingValue = m; });
    }
    constexpr OptionSpec withContinuation(int indent) const {
        return copy([&](OptionSpec& o) { o.continuation = indent; });
    }
    constexpr OptionSpec asHidden(bool h = true) const {
        return copy([&](OptionSpec& o) { o.hidden = h; });
    }

  private:
    template <class F>
    constexpr OptionSpec copy(F f) const {
        OptionSpec o = *this;
        f(o);
        return o;
    }
};

// A row: NAME, VALUE (empty for a flag), the default as --help states it, the help text.
constexpr OptionSpec option(std::string_view name, std::string_view value,
                            std::string_view defaultValue, std::string_view help) {
    OptionSpec o;
    o.name = name;
    o.value = value;
    o.defaultValue = defaultValue;
    o.help = help;
    return o;
}
// A help-only row: LABEL and its text (the Commands list, the --device paragraph).
constexpr OptionSpec helpRow(std::string_view label, std::string_view help) {
    OptionSpec o;
    o.label = label;
    o.help = help;
    return o;
}

// A command's syntax around its table.
struct CommandSyntax {
    std::string_view command;             // "apply", in the messages
    std::span<const OptionSpec> options;  // the table
    // The message for an unknown option; "%s" stands for the option (printable()).
    std::string_view unknownOption;
    // Positional arguments: collected when refusePositional is empty, else this message ("%s"
    // stands for the argument).
    std::string_view refusePositional;
    // -h/--help: stops the parse at once (the usual), or is noted and the parse goes on (vqm
    // bench, whose later errors still count).
    bool helpStops = true;
    std::string_view errorPrefix;    // put before every message of the table's rows
    bool splitDashDashOnly = false;  // "NAME=VALUE" only for arguments that start with --
    // The transform chain (or any position-dependent consumer), offered each argument first.
    std::function<Result<Matched>(std::span<const std::string_view>, std::size_t&)> chain;
};

struct ParsedCommandLine {
    bool help = false;
    std::vector<std::string_view> positional;
};

// Sets row `row` of the table from `value` (empty for a flag); its error messages are the
// command's own.
using OptionSetter = std::function<Status(std::size_t row, std::string_view value)>;

// Walks args against the table. Every error is a usage error (Errc::invalid_argument).
Result<ParsedCommandLine> parseCommandLine(const CommandSyntax& syntax,
                                           std::span<const std::string_view> args,
                                           const OptionSetter& set);

// The rows of --help for `options`, one per row (and its further lines): "  LABEL" padded to
// `column`, or followed by two spaces when longer, then the help text.
std::string formatOptions(std::span<const OptionSpec> options, std::size_t column);

// The index of `name` in the table (rows with an empty name, help-only ones, never match);
// options.size() when absent.
std::size_t optionIndex(std::span<const OptionSpec> options, std::string_view name);

// A row of a command's table with its setter, which writes the value into the command's options
// O (a flag's value is empty). Help-only rows (-h, --help) have no name and no setter.
template <class O>
struct OptionRow {
    OptionSpec spec;
    Status (*set)(O& options, std::string_view value) = nullptr;
};

// The setter of a flag row: sets options.*Flag.
template <class O, bool O::*Flag>
Status setFlag(O& options, std::string_view) {
    options.*Flag = true;
    return {};
}

// The setter of a row whose value is one of a few words: out takes the word's value, or the
// error is "OPTION: 'VALUE' is not ALTERNATIVES".
template <class E, std::size_t N>
Status setChoice(E& out, std::string_view option, std::string_view value,
                 const std::pair<std::string_view, E> (&choices)[N],
                 std::string_view alternatives) {
    for (const auto& [word, e] : choices)
        if (value == word) {
            out = e;
            return {};
        }
    return usage(std::string(option) + ": '" + printable(value) + "' is not " +
                 std::string(alternatives));
}

// The help row every command lists last.
constexpr OptionSpec helpOptionSpec() {
    return helpRow("-h, --help", "this help");
}

// parseCommandLine() over a table of OptionRows: each row's setter fills `options`.
template <class O, std::size_t N>
Result<ParsedCommandLine> parseOptions(CommandSyntax syntax, const OptionRow<O> (&rows)[N],
                                       std::span<const std::string_view> args, O& options) {
    std::array<OptionSpec, N> specs;
    for (std::size_t k = 0; k < N; ++k) specs[k] = rows[k].spec;
    syntax.options = specs;
    return parseCommandLine(syntax, args, [&](std::size_t row, std::string_view value) {
        return rows[row].set(options, value);
    });
}

// parseOptions() for a command that takes the transform chain (transform_options.hpp): the
// chain's parser is offered each argument first, and `chain` is its result (left as it was
// under -h/--help). `beforeChain` (when given) judges the parse before the chain is ended, so
// that its error comes first.
template <class O, std::size_t N>
Result<ParsedCommandLine> parseOptionsWithChain(
    CommandSyntax syntax, const OptionRow<O> (&rows)[N], std::span<const std::string_view> args,
    O& options, TransformChain& chain,
    const std::function<Status(const ParsedCommandLine&)>& beforeChain = {}) {
    TransformOptionParser transforms;
    syntax.chain = [&](std::span<const std::string_view> a, std::size_t& i) {
        return transforms.consume(a, i);
    };
    auto parsed = parseOptions(syntax, rows, args, options);
    if (!parsed || parsed->help) return parsed;
    if (beforeChain)
        if (auto s = beforeChain(*parsed); !s) return s.error();
    auto finished = transforms.finish();
    if (!finished) return finished.error();
    chain = std::move(*finished);
    return parsed;
}

// formatOptions() over a table of OptionRows.
template <class O, std::size_t N>
std::string formatOptions(const OptionRow<O> (&rows)[N], std::size_t column) {
    std::array<OptionSpec, N> specs;
    for (std::size_t k = 0; k < N; ++k) specs[k] = rows[k].spec;
    return formatOptions(std::span<const OptionSpec>(specs), column);
}

}  // namespace vqm::cli
