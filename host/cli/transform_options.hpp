// The transform options that every vqm command shares: a chain of VQM transforms given on the
// command line, parsed without main() so that commands, tests and fuzzers can reuse it.
//
//   --translate X,Y,Z        v
//   --rotate AX,AY,AZ,DEG    q, axis-angle in degrees (the axis need not be unit, not zero)
//   --quat W,X,Y,Z           q, normalised (zero or non-finite is an error)
//   --scale S | SX,SY,SZ     M = diag(s)
//   --matrix A00 ... A33     an affine 4x4, 16 numbers row-major, decomposed by vqm::fromMatrix
//   --then                   starts the next transform of the chain
//   --invert                 inverts the whole chain
//
// Every option also takes the --opt=value form. Within one transform the parts apply in the
// order of formula (1), scale, then rotate, then translate, whatever their order on the command
// line; a part given twice in one transform (--rotate with --quat counts as twice) is an error,
// and --matrix stands alone in its transform. `A --then B` applies A first, then B: the chain is
// B * A = vqm::compose(B, A).
//
// Why hand-written and not CLI11: the meaning of an option depends on
// its position (which --then group it falls in) and one option (--matrix) takes 16 values.
// CLI11 collects each option's values into one vector without their positions relative to other
// options, so the groups would have to be rebuilt from a raw argument scan anyway.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::cli {

// A bad-usage error (exit code 2): Errc::invalid_argument with the message.
inline Error usage(std::string message) {
    return makeError(Errc::invalid_argument, std::move(message));
}

// True for "--translate", "-h" and the like, false for "-1.5" or "-.5,2,3".
inline bool looksLikeOption(std::string_view arg) {
    if (arg.size() < 2 || arg[0] != '-') return false;
    const char c = arg[1] == '-' && arg.size() > 2 ? arg[2] : arg[1];
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}

// Process exit codes of every vqm command.
enum class ExitCode : int {
    success = 0,
    failure = 1,  // bad data, an I/O error, or a chain that cannot be resolved (singular --invert)
    usage = 2,    // bad command line, including a bad option value (a zero --quat)
};

// A parsed chain: steps in the order they apply to a point (steps[0] first), each a valid VQM
// built in double precision. An empty chain is the identity.
struct TransformChain {
    std::vector<VQMd> steps;
    bool invert = false;
};

// Whether TransformOptionParser::consume took the argument.
enum class Matched : bool { no = false, yes = true };

// Collects transform options from an argument list in which other options may be interleaved:
// a command offers each argument to consume() first and handles it itself on Matched::no.
// Every error this class reports is a usage error (ExitCode::usage); its message names the
// option and does not start with "vqm: ".
class TransformOptionParser {
  public:
    // If args[i] is a transform option, consumes it and its values, sets i to the first argument
    // after them, and returns Matched::yes. Returns Matched::no, i unchanged, for any other
    // argument. On an error i is unspecified and the parser should be discarded.
    Result<Matched> consume(std::span<const std::string_view> args, std::size_t& i);

    // Ends the chain. Fails when the chain ends with --then (an empty last transform).
    Result<TransformChain> finish();

  private:
    // The parts of the transform being collected (between two --then).
    struct Group {
        bool hasTranslate = false, hasRotation = false, hasScale = false, hasMatrix = false;
        std::string rotationOption;  // --rotate or --quat, whichever gave it
        Vec3<double> translate{0.0};
        Quat<double> rotation = quatWXYZ(1.0, 0.0, 0.0, 0.0);
        Vec3<double> scale{1.0};
        VQMd matrix;
        bool empty() const { return !hasTranslate && !hasRotation && !hasScale && !hasMatrix; }
    };
    Result<VQMd> closeGroup() const;
    Status claim(bool& has, std::string_view option, std::string_view kind);
    // The steps of consume(): --then/--invert, and each part of a transform from its value.
    Status consumeFlag(std::string_view name, bool hasValue);
    Status addTranslate(std::string_view value);
    Status addRotation(std::string_view name, std::string_view value);
    Status addScale(std::string_view value);
    Status addMatrix(std::string_view value, std::span<const std::string_view> args,
                     std::size_t& next);

    TransformChain chain_;
    Group group_;
    bool invertSeen_ = false;
    bool thenPending_ = false;  // a --then was given and no part has followed yet
};

// Parses an argument list that holds transform options only.
Result<TransformChain> parseTransformChain(std::span<const std::string_view> args);

// The single transform of the chain: steps[n-1] * ... * steps[0], inverted under --invert.
// Fails (ExitCode::failure) when --invert meets a singular M, or when composing overflows.
Result<VQMd> resolve(const TransformChain& chain);

// Parses `text` as exactly `count` finite numbers separated by commas (or white space). The
// error names `option`. Numbers are decimal or scientific, with an optional sign.
Result<std::vector<double>> parseNumberList(std::string_view text, std::size_t count,
                                            std::string_view option);

// The paragraph of --help that describes these options, shared by every command.
std::string_view transformOptionsHelp();

// `text` made printable for a one-line message: control characters escaped, long text cut.
std::string printable(std::string_view text, std::size_t maxLength = 40);

}  // namespace vqm::cli
