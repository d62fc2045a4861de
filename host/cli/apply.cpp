#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "commands.hpp"
#include "point_text.hpp"
#include "vqm/jobs.hpp"

namespace vqm::cli {
namespace {

Error usage(std::string message) {
    return makeError(Errc::invalid_argument, std::move(message));
}

bool looksLikeOption(std::string_view arg) {
    if (arg.size() < 2 || arg[0] != '-') return false;
    const char c = arg[1] == '-' && arg.size() > 2 ? arg[2] : arg[1];
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}

class CpuReferenceEngine final : public PointEngine {
  public:
    std::string_view name() const override { return "cpu reference"; }
    Status transformBatch(const ResolvedChain& chain, std::span<float> xyz) override {
        return run(chain.transformFloat, xyz);
    }
    Status transformBatch(const ResolvedChain& chain, std::span<double> xyz) override {
        return run(chain.transform, xyz);
    }

  private:
    template <typename T>
    static Status run(const BasicVQM<T>& transform, std::span<T> xyz) {
        TransformPointsJob<T> job;
        job.transform = transform;
        job.input = packed(std::span<const T>(xyz));
        job.output = packed(xyz);  // in place: the job allows input and output to be one array
        return job.run();
    }
};

template <typename T>
constexpr std::string_view precisionName() {
    return sizeof(T) == sizeof(float) ? "float" : "double";
}

template <typename T>
ExitCode stream(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                const StreamFds& fds) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    Clock::duration inEngine{};

    const std::size_t batch = options.batchPoints == 0 ? 1 : options.batchPoints;
    const RawBuffer<T> xyz(3 * batch);
    PointTextReader<T> reader(fds.in, options.readBlockBytes);
    PointTextWriter writer(fds.out);
    std::uint64_t points = 0;
    while (true) {
        const std::size_t n = reader.read(std::span<T>(xyz.data(), xyz.size()));
        if (n != 0) {
            const std::span<T> part(xyz.data(), 3 * n);
            const auto t0 = Clock::now();
            const Status s = engine.transformBatch(chain, part);
            inEngine += Clock::now() - t0;
            if (!s) {
                (void)writer.flush();  // the batches before this one, as for a bad line
                reportError(fds.err, std::string(engine.name()) + ": " + s.error().message);
                return ExitCode::failure;
            }
            if (auto w = writer.write(std::span<const T>(part)); !w) {
                reportError(fds.err, "standard output: " + w.error().message);
                return ExitCode::failure;
            }
            points += n;
        }
        if (const auto& e = reader.error()) {
            // The points before the bad line go out whole, so that the output shows where it
            // stopped; the exit status says it is incomplete.
            (void)writer.flush();
            reportError(fds.err, (e->code == Errc::io ? "standard input: " : "") + e->message);
            return ExitCode::failure;
        }
        if (n < batch) break;  // the end of the input
    }
    if (auto w = writer.flush(); !w) {
        reportError(fds.err, "standard output: " + w.error().message);
        return ExitCode::failure;
    }
    if (options.summary) {
        const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
        const double engineSeconds = std::chrono::duration<double>(inEngine).count();
        const double rate = seconds > 0.0 ? double(points) / seconds / 1e6 : 0.0;
        char line[256];
        std::snprintf(
            line, sizeof line,
            "summary: %llu points, %s precision, %.*s, %.3g s (transform %.3g s), %.3g million "
            "points/s",
            static_cast<unsigned long long>(points), precisionName<T>().data(),
            static_cast<int>(engine.name().size()), engine.name().data(), seconds, engineSeconds,
            rate);
        reportError(fds.err, line);
    }
    return ExitCode::success;
}

bool writeAll(int fd, std::string_view text) {
    while (!text.empty()) {
        const ssize_t n = ::write(fd, text.data(), text.size());
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        text.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
}

// --help and --version: text on standard output, which can fail too (vqm --help > /dev/full).
ExitCode writeText(const StreamFds& fds, std::string_view text) {
    if (writeAll(fds.out, text)) return ExitCode::success;
    reportError(fds.err, std::string("standard output: write failed: ") + std::strerror(errno));
    return ExitCode::failure;
}

}  // namespace

void reportError(int fd, std::string_view message) {
    std::string line = "vqm: ";
    line += message;
    line += '\n';
    (void)writeAll(fd, line);  // if standard error fails, nothing is left to tell
}

Result<ApplyOptions> parseApplyOptions(std::span<const std::string_view> args) {
    ApplyOptions options;
    TransformOptionParser transforms;
    bool precisionSeen = false;
    for (std::size_t i = 0; i < args.size();) {
        auto matched = transforms.consume(args, i);
        if (!matched) return matched.error();
        if (*matched == Matched::yes) continue;

        const std::string_view arg = args[i];
        const std::size_t eq = arg.find('=');
        const std::string_view name = arg.substr(0, eq);
        if (arg == "-h" || arg == "--help") {
            options.help = true;
            return options;
        }
        if (name == "--precision") {
            std::string_view value;
            if (eq != std::string_view::npos) {
                value = arg.substr(eq + 1);
            } else if (i + 1 < args.size()) {
                value = args[++i];
            } else {
                return usage("--precision needs a value: float or double");
            }
            if (precisionSeen) return usage("--precision given twice");
            precisionSeen = true;
            if (value == "float") {
                options.precision = Precision::float32;
            } else if (value == "double") {
                options.precision = Precision::float64;
            } else {
                return usage("--precision: '" + printable(value) + "' is not float or double");
            }
            ++i;
        } else if (name == "--summary") {
            if (eq != std::string_view::npos) return usage("--summary takes no value");
            if (options.summary) return usage("--summary given twice");
            options.summary = true;
            ++i;
        } else if (looksLikeOption(arg)) {
            return usage("apply: unknown option '" + printable(arg) + "' (see vqm apply --help)");
        } else {
            return usage("apply: unexpected argument '" + printable(arg) +
                         "': points are read on standard input (see vqm apply --help)");
        }
    }
    auto chain = transforms.finish();
    if (!chain) return chain.error();
    options.chain = std::move(*chain);
    return options;
}

Result<ResolvedChain> resolveForApply(const TransformChain& chain, Precision precision) {
    auto t = resolve(chain);
    if (!t) return t.error();
    ResolvedChain r{*t, t->cast<float>()};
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

std::unique_ptr<PointEngine> makeCpuReferenceEngine() {
    return std::make_unique<CpuReferenceEngine>();
}

ExitCode runApply(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                  const StreamFds& fds) {
    return options.precision == Precision::float32 ? stream<float>(options, chain, engine, fds)
                                                   : stream<double>(options, chain, engine, fds);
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
    // The --device choice goes here; for now the CPU reference is the only engine.
    const std::unique_ptr<PointEngine> engine = makeCpuReferenceEngine();
    return runApply(*options, *chain, *engine, fds);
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
            const bool applyTopic = command == "help" && args.size() > 1 && args[1] == "apply";
            return writeText(fds, applyTopic ? applyHelp() : vqmHelp());
        }
        if (command == "--version") {
            return writeText(fds, "vqm " + std::string(vqmVersion()) + "\n");
        }
        if (command == "apply") return applyCommand(args.subspan(1), fds);
        if (looksLikeOption(command))
            reportError(fds.err, "unknown option '" + printable(command) + "' (see vqm --help)");
        else
            reportError(fds.err, "unknown command '" + printable(command) + "' (see vqm --help)");
        return ExitCode::usage;
    } catch (const std::exception& e) {
        // Nothing in vqm is expected to throw here; std::bad_alloc is the likely one.
        reportError(fds.err, std::string("internal error: ") + e.what());
        return ExitCode::failure;
    }
}

}  // namespace vqm::cli
