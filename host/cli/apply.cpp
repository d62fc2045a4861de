#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include <limits>
#include <vector>

#include "bench_command.hpp"
#include "commands.hpp"
#include "engines.hpp"
#include "gltf_commands.hpp"
#include "point_text.hpp"
#include "transform_command.hpp"
#include "vqm/jobs.hpp"

namespace vqm::cli {
namespace {

template <typename T>
constexpr std::string_view precisionName() {
    return sizeof(T) == sizeof(float) ? "float" : "double";
}

// --verify: every point against the CPU reference in double.
struct Verification {
    double maxAbs = 0.0, maxRel = 0.0, worstRatio = 0.0;  // ratio: difference / bound
    std::uint64_t compared = 0, beyond = 0, firstBeyond = 0;
};

template <typename T>
void verifyBatch(const ResolvedChain& chain, Precision precision, const PointEngine& engine,
                 std::span<const double> in, std::span<double> ref, std::span<const T> out,
                 std::uint64_t firstPoint, Verification& v) {
    std::copy(in.begin(), in.end(), ref.begin());
    TransformPointsJob<double> job;
    job.transform = chain.transform;
    job.input = packed(std::span<const double>(ref));
    job.output = packed(ref);
    (void)job.run();  // in place on a valid packed span: cannot fail
    for (std::size_t i = 0; i < ref.size(); i += 3) {
        const Vec3<double> r(in[i], in[i + 1], in[i + 2]);
        const double bound = engine.errorBound(chain, precision, r);
        const double scale =
            std::max({std::abs(ref[i]), std::abs(ref[i + 1]), std::abs(ref[i + 2])});
        for (std::size_t k = 0; k < 3; ++k) {
            // A non-finite reference (an inf or nan input) is not compared: IEEE arithmetic in
            // another order may turn inf into nan.
            if (!std::isfinite(ref[i + k])) continue;
            const double got = static_cast<double>(out[i + k]);
            const double d = std::isfinite(got) ? std::abs(got - ref[i + k])
                                                : std::numeric_limits<double>::infinity();
            ++v.compared;
            v.maxAbs = std::max(v.maxAbs, d);
            if (scale > 0.0 && std::isfinite(scale)) v.maxRel = std::max(v.maxRel, d / scale);
            const double ratio = bound > 0.0 ? d / bound : (d > 0.0 ? HUGE_VAL : 0.0);
            v.worstRatio = std::max(v.worstRatio, ratio);
            if (!(d <= bound)) {
                if (v.beyond == 0) v.firstBeyond = firstPoint + i / 3 + 1;
                ++v.beyond;
            }
        }
    }
}

using Clock = std::chrono::steady_clock;

// What the batches of one run added up to.
struct StreamTotals {
    std::uint64_t points = 0;
    Clock::duration inEngine{};
    Verification verification;
};

// Reads, transforms (and verifies) and writes batch after batch until the end of the input.
// On an error: one line on err, the output flushed up to the last whole batch, failure.
template <typename T>
ExitCode streamBatches(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                       const StreamFds& fds, StreamTotals& totals) {
    const std::size_t batch = options.batchPoints == 0 ? 1 : options.batchPoints;
    const RawBuffer<T> xyz(3 * batch);
    std::vector<double> verifyIn(options.verify ? 3 * batch : 0), verifyRef(verifyIn.size());
    PointTextReader<T> reader(fds.in, options.readBlockBytes);
    PointTextWriter writer(fds.out);
    const auto fail = [&](std::string message) {
        (void)writer.flush();  // the points before the failure go out whole
        reportError(fds.err, message);
        return ExitCode::failure;
    };
    while (true) {
        const std::size_t n = reader.read(std::span<T>(xyz.data(), xyz.size()));
        if (n != 0) {
            const std::span<T> part(xyz.data(), 3 * n);
            if (options.verify) std::copy(part.begin(), part.end(), verifyIn.begin());
            const auto t0 = Clock::now();
            const Status s = engine.transformBatch(chain, part);
            totals.inEngine += Clock::now() - t0;
            if (!s) return fail(std::string(engine.name()) + ": " + s.error().message);
            if (options.verify)
                verifyBatch<T>(chain, options.precision, engine,
                               std::span<const double>(verifyIn.data(), 3 * n),
                               std::span<double>(verifyRef.data(), 3 * n), std::span<const T>(part),
                               totals.points, totals.verification);
            if (auto w = writer.write(std::span<const T>(part)); !w) {
                reportError(fds.err, "standard output: " + w.error().message);
                return ExitCode::failure;
            }
            totals.points += n;
        }
        // A bad line: the output shows where it stopped; the exit status says it is incomplete.
        if (const auto& e = reader.error())
            return fail((e->code == Errc::io ? "standard input: " : "") + e->message);
        if (n < batch) break;  // the end of the input
    }
    if (auto w = writer.flush(); !w) {
        reportError(fds.err, "standard output: " + w.error().message);
        return ExitCode::failure;
    }
    return ExitCode::success;
}

// The --summary line (without "vqm: ").
std::string summaryLine(std::string_view precision, const PointEngine& engine, double seconds,
                        const StreamTotals& totals, bool verify, std::string_view choice) {
    const double engineSeconds = std::chrono::duration<double>(totals.inEngine).count();
    auto mps = [&](double s) { return s > 0.0 ? double(totals.points) / s / 1e6 : 0.0; };
    std::string line = "summary: " + std::to_string(totals.points) + " points, " +
                       std::string(precision) + " precision, " + std::string(engine.name());
    char buf[512];
    std::snprintf(buf, sizeof buf, ", %.3g s (transform %.3g s", seconds, engineSeconds);
    line += buf;
    if (engine.deviceSeconds() >= 0.0) {
        std::snprintf(buf, sizeof buf, ", device kernels %.3g s", engine.deviceSeconds());
        line += buf;
    }
    std::snprintf(buf, sizeof buf,
                  "), transform %.4g million points/s, overall %.4g million points/s",
                  mps(engineSeconds), mps(seconds));
    line += buf;
    if (verify) {
        const Verification& v = totals.verification;
        std::snprintf(buf, sizeof buf,
                      ", verify: largest difference from the CPU reference %.3g absolute, "
                      "%.3g relative, %.3g of the bound (%s)",
                      v.maxAbs, v.maxRel, v.worstRatio, v.beyond == 0 ? "pass" : "FAIL");
        line += buf;
    }
    if (!choice.empty()) line += "; " + std::string(choice);
    return line;
}

// The --verify failure line (without "vqm: ").
std::string verifyFailureLine(const Verification& v) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "--verify: %llu of %llu coordinates differ from the CPU reference by more "
                  "than the bound 16 eps (|v|_inf + ||M||_F |r|_2) (largest %.3g, %.3g times "
                  "the bound; first at point %llu)",
                  static_cast<unsigned long long>(v.beyond),
                  static_cast<unsigned long long>(v.compared), v.maxAbs, v.worstRatio,
                  static_cast<unsigned long long>(v.firstBeyond));
    return buf;
}

template <typename T>
ExitCode stream(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                const StreamFds& fds, std::string_view choice) {
    const auto start = Clock::now();
    StreamTotals totals;
    if (const ExitCode code = streamBatches<T>(options, chain, engine, fds, totals);
        code != ExitCode::success)
        return code;
    if (options.summary) {
        const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
        reportError(fds.err, summaryLine(precisionName<T>(), engine, seconds, totals,
                                         options.verify, choice));
    }
    if (totals.verification.beyond != 0) {
        reportError(fds.err, verifyFailureLine(totals.verification));
        return ExitCode::failure;
    }
    return ExitCode::success;
}

// The options of vqm apply besides the transform chain (TransformOptionParser, offered each
// argument first). Help: the rows at column 28, then the shared --device and chain paragraphs.
Status setPrecision(ApplyOptions& o, std::string_view value) {
    static constexpr std::pair<std::string_view, Precision> kWords[] = {
        {"float", Precision::float32}, {"double", Precision::float64}};
    return setChoice(o.precision, "--precision", value, kWords, "float or double");
}

constexpr OptionRow<ApplyOptions> kApplyOptions[] = {
    {option("--precision", "float|double", "double",
            "arithmetic and output precision (default double); the chain is\n"
            "composed in double, then rounded once to float")
         .withMissingValue("--precision needs a value: float or double"),
     setPrecision},
    {option("--summary", "", "",
            "one line on standard error: points, precision, the device (and,\n"
            "under auto, what it chose and why), seconds, million points per\n"
            "second of the transform itself and overall (from the first read\n"
            "to the last write; opening the device is not counted), and with\n"
            "--verify the largest difference"),
     setFlag<ApplyOptions, &ApplyOptions::summary>},
    {option("--verify", "", "",
            "also transform every point in double with the CPU reference and\n"
            "compare: the summary gives the largest absolute and relative\n"
            "difference, and vqm exits 1 if any coordinate differs by more than\n"
            "16 eps (|v|_inf + ||M||_F |r|_2), eps = 2^-23 in float precision and\n"
            "2^-52 in double (r the input point, [v, q, M] the chain); on a\n"
            "Vulkan device in double precision 16 * 2^-23 ||M||_F |r - o|_2 is\n"
            "added (o the batch's local origin, see below)"),
     setFlag<ApplyOptions, &ApplyOptions::verify>},
    {formOptionSpec(),
     [](ApplyOptions& o, std::string_view v) { return setEngineForm(o.engine, v); }},
    {deviceOptionSpec({}, true),
     [](ApplyOptions& o, std::string_view v) { return setDeviceChoice(o.device, v); }},
    {helpOptionSpec()},
};

constexpr std::string_view kApplyUsage =
    "Usage: vqm apply [TRANSFORM] [--device D] [--precision float|double] [--verify] [--summary]\n"
    "                 < in.xyz > out.xyz\n";

constexpr std::string_view kApplyIntro = R"(
Reads points on standard input, one "x y z" line each, and writes each transformed point as one
"x y z" line on standard output, in input order, streaming (the input is never held whole).

Input: three numbers per line separated by spaces or tabs (CRLF line ends are accepted). Empty
lines, blank lines and lines whose first non-blank character is '#' are skipped and produce no
output. Any other line must hold exactly three numbers; "inf" and "nan" pass through. A bad line
stops vqm with one error naming its line number (counting every line from 1) and exit status 1;
the points before it have been written, so such output is incomplete.
Output: each number in the shortest form that reads back as the same value: at most 9
significant digits in float precision, 17 in double.

Options:
)";

constexpr std::string_view kApplyOutro = R"(
Double precision on a Vulkan device: the GPU computes in float, so each batch (65536 points) is
moved to a local origin o, the centre of its bounding box, in double; the GPU transforms the
float offsets r - o by R M, and T(o) is added back in double. The error is float rounding of
|M| |r - o| rather than of |M| |r| + |v|: close to double accuracy for data far from the origin
and small in extent, float accuracy of the extent otherwise. Use --device cpu for full double.

)";

constexpr std::string_view kExample = R"(
Example: scale x by 2, turn 90 degrees about z, then move by (1,2,3); then undo it:
  printf '1 1 1\n' | vqm apply --scale 2,1,1 --rotate 0,0,1,90 --translate 1,2,3
  4.440892098500626e-16 4 4           (0 4 4 to the rounding of a 90 degree turn, on the CPU)
  vqm apply --scale 2,1,1 --rotate 0,0,1,90 --translate 1,2,3 --invert < out.xyz
A chain: turn about z, then about x (the second transform applies to the result of the first):
  vqm apply --rotate 0,0,1,30 --then --rotate 1,0,0,90 --precision float < in.xyz

Exit status: 0 success; 1 bad data or another failure (a bad input line, a read or write
error, --invert of a chain with a singular scale); 2 bad usage (an unknown option, a bad option
value such as a zero --quat).
)";

CommandSyntax applySyntax() {
    CommandSyntax syntax;
    syntax.command = "apply";
    syntax.unknownOption = "apply: unknown option '%s' (see vqm apply --help)";
    syntax.refusePositional =
        "apply: unexpected argument '%s': points are read on standard input (see vqm apply "
        "--help)";
    return syntax;
}

}  // namespace

Result<ApplyOptions> parseApplyOptions(std::span<const std::string_view> args) {
    ApplyOptions options;
    auto parsed = parseOptionsWithChain(applySyntax(), kApplyOptions, args, options, options.chain);
    if (!parsed) return parsed.error();
    options.help = parsed->help;
    return options;
}

Result<ResolvedChain> resolveForApply(const TransformChain& chain, Precision precision) {
    auto t = resolve(chain);
    if (!t) return t.error();
    ResolvedChain r{*t, t->cast<float>()};
    const Mat3<double>& lin = t->M();
    for (int c = 0; c < 3; ++c)
        for (int row = 0; row < 3; ++row) r.normM += lin[c][row] * lin[c][row];
    r.normM = std::sqrt(r.normM);
    r.normV = std::max({std::abs(t->v().x), std::abs(t->v().y), std::abs(t->v().z)});
    if (precision == Precision::float32) {
        const Mat4<float> m = r.transformFloat.toMatrix();
        for (int c = 0; c < 4; ++c)
            for (int row = 0; row < 3; ++row)
                if (!std::isfinite(m[c][row]))
                    return makeError(
                        Errc::non_finite,
                        "the transform overflows float precision (try --precision double)");
    }
    return r;
}

ExitCode runApply(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                  const StreamFds& fds, std::string_view choice) {
    return options.precision == Precision::float32
               ? stream<float>(options, chain, engine, fds, choice)
               : stream<double>(options, chain, engine, fds, choice);
}

ExitCode applyCommand(std::span<const std::string_view> args, const StreamFds& fds) {
    auto options = parseApplyOptions(args);
    if (!options) {
        reportError(fds.err, options.error().message);
        return ExitCode::usage;
    }
    if (options->help) {
        return writeText(fds, applyHelp());
    }
    auto chain = resolveForApply(options->chain, options->precision);
    if (!chain) {
        reportError(fds.err, chain.error().message);
        return ExitCode::failure;
    }
    // The device: chosen once, opened once (one Vulkan context for every batch).
    ExitCode code = ExitCode::success;
    auto device = openCommandEngine(options->device, options->engine, fds.err, code);
    if (!device) return code;
    code = runApply(*options, *chain, *device->engine, fds,
                    options->device.by == DeviceChoice::By::automatic ? device->plan.why : "");
    device->engine.reset();  // messages while the context is destroyed count too
    if (auto failure = device->validationFailure(); failure && code == ExitCode::success) {
        reportError(fds.err, *failure);
        code = ExitCode::failure;
    }
    return code;
}

std::string_view applyHelp() {
    static const std::string text = std::string(kApplyUsage) + std::string(kApplyIntro) +
                                    formatOptions(kApplyOptions, 28) + std::string(kApplyOutro) +
                                    std::string(deviceOptionHelp()) + "\n" +
                                    std::string(transformOptionsHelp()) + std::string(kExample);
    return text;
}

std::string_view applyExample() {
    return kExample;
}

}  // namespace vqm::cli
