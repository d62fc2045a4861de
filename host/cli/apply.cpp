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

template <typename T>
ExitCode stream(const ApplyOptions& options, const ResolvedChain& chain, PointEngine& engine,
                const StreamFds& fds, std::string_view choice) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    Clock::duration inEngine{};

    const std::size_t batch = options.batchPoints == 0 ? 1 : options.batchPoints;
    const RawBuffer<T> xyz(3 * batch);
    std::vector<double> verifyIn, verifyRef;
    if (options.verify) {
        verifyIn.resize(3 * batch);
        verifyRef.resize(3 * batch);
    }
    Verification verification;
    PointTextReader<T> reader(fds.in, options.readBlockBytes);
    PointTextWriter writer(fds.out);
    std::uint64_t points = 0;
    while (true) {
        const std::size_t n = reader.read(std::span<T>(xyz.data(), xyz.size()));
        if (n != 0) {
            const std::span<T> part(xyz.data(), 3 * n);
            if (options.verify) std::copy(part.begin(), part.end(), verifyIn.begin());
            const auto t0 = Clock::now();
            const Status s = engine.transformBatch(chain, part);
            inEngine += Clock::now() - t0;
            if (!s) {
                (void)writer.flush();  // the batches before this one, as for a bad line
                reportError(fds.err, std::string(engine.name()) + ": " + s.error().message);
                return ExitCode::failure;
            }
            if (options.verify)
                verifyBatch<T>(chain, options.precision, engine,
                               std::span<const double>(verifyIn.data(), 3 * n),
                               std::span<double>(verifyRef.data(), 3 * n), std::span<const T>(part),
                               points, verification);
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
        auto mps = [&](double s) { return s > 0.0 ? double(points) / s / 1e6 : 0.0; };
        std::string line = "summary: " + std::to_string(points) + " points, " +
                           std::string(precisionName<T>()) + " precision, " +
                           std::string(engine.name());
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
        if (options.verify) {
            std::snprintf(buf, sizeof buf,
                          ", verify: largest difference from the CPU reference %.3g absolute, "
                          "%.3g relative, %.3g of the bound (%s)",
                          verification.maxAbs, verification.maxRel, verification.worstRatio,
                          verification.beyond == 0 ? "pass" : "FAIL");
            line += buf;
        }
        if (!choice.empty()) line += "; " + std::string(choice);
        reportError(fds.err, line);
    }
    if (verification.beyond != 0) {
        char buf[512];
        std::snprintf(buf, sizeof buf,
                      "--verify: %llu of %llu coordinates differ from the CPU reference by more "
                      "than the bound 16 eps (|v|_inf + ||M||_F |r|_2) (largest %.3g, %.3g times "
                      "the bound; first at point %llu)",
                      static_cast<unsigned long long>(verification.beyond),
                      static_cast<unsigned long long>(verification.compared), verification.maxAbs,
                      verification.worstRatio,
                      static_cast<unsigned long long>(verification.firstBeyond));
        reportError(fds.err, buf);
        return ExitCode::failure;
    }
    return ExitCode::success;
}

}  // namespace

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

Result<ApplyOptions> parseApplyOptions(std::span<const std::string_view> args) {
    ApplyOptions options;
    TransformOptionParser transforms;
    DeviceOptionParser device;
    bool precisionSeen = false;
    for (std::size_t i = 0; i < args.size();) {
        const auto matched = consumeSharedOptions(transforms, device, args, i);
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
        } else if (name == "--verify") {
            if (eq != std::string_view::npos) return usage("--verify takes no value");
            if (options.verify) return usage("--verify given twice");
            options.verify = true;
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
    options.device = device.choice();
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

double PointEngine::errorBound(const ResolvedChain& chain, Precision precision,
                               const Vec3<double>& r) const {
    const double eps = precision == Precision::float32 ? std::numeric_limits<float>::epsilon()
                                                       : std::numeric_limits<double>::epsilon();
    return 16.0 * eps * (chain.normV + chain.normM * glm::length(r));
}

std::unique_ptr<PointEngine> makeCpuReferenceEngine() {
    return std::make_unique<CpuReferenceEngine>();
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
    const DeviceInventory inventory =
        options->device.by == DeviceChoice::By::cpu ? DeviceInventory{} : probeDevices();
    auto plan = chooseDevice(options->device, inventory);
    if (!plan) {
        reportError(fds.err, plan.error().message);
        return plan.error().code == Errc::invalid_argument ? ExitCode::usage : ExitCode::failure;
    }
    std::shared_ptr<ValidationSink> sink;
    if (validationRequested() && plan->target == DevicePlan::Target::vulkan) {
        sink = std::make_shared<ValidationSink>();
        sink->errFd = fds.err;
    }
    ExitCode code = ExitCode::success;
    {
        auto engine = openEngine(*plan, sink);
        if (!engine) {
            reportError(fds.err, engine.error().message);
            return ExitCode::failure;
        }
        code = runApply(*options, *chain, **engine, fds,
                        options->device.by == DeviceChoice::By::automatic ? plan->why : "");
    }
    // Messages while the context was destroyed count too.
    if (sink && sink->count.load() != 0 && code == ExitCode::success) {
        reportError(fds.err, "the Vulkan validation layer reported " +
                                 std::to_string(sink->count.load()) + " message(s)");
        code = ExitCode::failure;
    }
    return code;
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
            const std::string_view topic = command == "help" && args.size() > 1 ? args[1] : "";
            return writeText(fds, topic == "apply"       ? applyHelp()
                                  : topic == "devices"   ? devicesHelp()
                                  : topic == "transform" ? transformHelp()
                                  : topic == "bench"     ? benchHelp()
                                  : topic == "pose"      ? poseHelp()
                                  : topic == "skin"      ? skinHelp()
                                                         : vqmHelp());
        }
        if (command == "--version") {
            return writeText(fds, "vqm " + std::string(vqmVersion()) + "\n");
        }
        if (command == "apply") return applyCommand(args.subspan(1), fds);
        if (command == "devices") return devicesCommand(args.subspan(1), fds);
        if (command == "transform") return transformCommand(args.subspan(1), fds);
        if (command == "bench") return benchCommand(args.subspan(1), fds);
        if (command == "pose") return poseCommand(args.subspan(1), fds);
        if (command == "skin") return skinCommand(args.subspan(1), fds);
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
