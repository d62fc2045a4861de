#include "option_table.hpp"

namespace vqm::cli {
namespace {

std::string fill(std::string_view format, std::string_view arg) {
    std::string s(format);
    if (const std::size_t p = s.find("%s"); p != std::string::npos) s.replace(p, 2, printable(arg));
    return s;
}

// The argument split at its first '=' (not for arguments without "--" under splitDashDashOnly).
struct NameValue {
    std::string_view name, value;
    bool hasValue = false;
};
NameValue split(std::string_view arg, bool dashDashOnly) {
    const std::size_t eq = arg.find('=');
    if (eq == std::string_view::npos || (dashDashOnly && arg.rfind("--", 0) != 0))
        return {arg, {}, false};
    return {arg.substr(0, eq), arg.substr(eq + 1), true};
}

// The value of row `spec` at args[i] (moving i past it), or the usage error.
Result<std::string_view> takeValue(const CommandSyntax& syntax, const OptionSpec& spec,
                                   const NameValue& nv, std::span<const std::string_view> args,
                                   std::size_t& i) {
    if (nv.hasValue) return nv.value;
    if (i + 1 >= args.size())
        return usage(spec.missingValue.empty() ? std::string(syntax.errorPrefix) +
                                                     std::string(spec.name) + " needs a value"
                                               : std::string(spec.missingValue));
    const std::string_view value = args[++i];
    if (!spec.optionAsValue && looksLikeOption(value))
        return usage(std::string(syntax.errorPrefix) + std::string(spec.name) +
                     " needs a value, got the option '" + printable(value) + "'");
    return value;
}

}  // namespace

std::size_t optionIndex(std::span<const OptionSpec> options, std::string_view name) {
    for (std::size_t k = 0; k < options.size(); ++k)
        if (!options[k].name.empty() && options[k].name == name) return k;
    return options.size();
}

Result<ParsedCommandLine> parseCommandLine(const CommandSyntax& syntax,
                                           std::span<const std::string_view> args,
                                           const OptionSetter& set) {
    ParsedCommandLine parsed;
    std::vector<bool> seen(syntax.options.size(), false);
    const auto twice = [&](const OptionSpec& spec) {
        return usage(std::string(syntax.errorPrefix) + std::string(spec.name) + " given twice");
    };
    for (std::size_t i = 0; i < args.size();) {
        if (syntax.chain) {
            auto matched = syntax.chain(args, i);
            if (!matched) return matched.error();
            if (*matched == Matched::yes) continue;
        }
        const std::string_view arg = args[i];
        if (arg == "-h" || arg == "--help") {
            parsed.help = true;
            if (syntax.helpStops) return parsed;
            ++i;
            continue;
        }
        const NameValue nv = split(arg, syntax.splitDashDashOnly);
        const std::size_t row = optionIndex(syntax.options, nv.name);
        if (row == syntax.options.size()) {
            if (looksLikeOption(arg)) return usage(fill(syntax.unknownOption, arg));
            if (!syntax.refusePositional.empty()) return usage(fill(syntax.refusePositional, arg));
            parsed.positional.push_back(arg);
            ++i;
            continue;
        }
        const OptionSpec& spec = syntax.options[row];
        if (seen[row] && spec.repeat == Repeat::refusedBeforeValue) return twice(spec);
        std::string_view value;
        if (spec.value.empty()) {
            if (nv.hasValue)
                return usage(std::string(syntax.errorPrefix) + std::string(spec.name) +
                             " takes no value");
        } else {
            auto v = takeValue(syntax, spec, nv, args, i);
            if (!v) return v.error();
            value = *v;
        }
        if (seen[row] && spec.repeat != Repeat::allowed) return twice(spec);
        seen[row] = true;
        if (auto s = set(row, value); !s) return s.error();
        ++i;
    }
    return parsed;
}

std::string formatOptions(std::span<const OptionSpec> options, std::size_t column) {
    std::string out;
    for (const OptionSpec& o : options) {
        if (o.hidden) continue;
        std::string line = "  ";
        if (!o.label.empty()) {
            line += o.label;
        } else {
            line += o.name;
            if (!o.value.empty()) line += " " + std::string(o.value);
        }
        if (line.size() + 2 <= column)
            line.resize(column, ' ');
        else
            line += "  ";
        const std::string indent(o.continuation < 0 ? column : std::size_t(o.continuation), ' ');
        std::string_view help = o.help;
        for (bool first = true; !help.empty(); first = false) {
            const std::size_t nl = help.find('\n');
            const std::string_view part = help.substr(0, nl);
            out += (first ? line : indent) + std::string(part) + "\n";
            help = nl == std::string_view::npos ? std::string_view() : help.substr(nl + 1);
        }
    }
    return out;
}

}  // namespace vqm::cli
