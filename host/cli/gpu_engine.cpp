#include "gpu_engine.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "vqm/gpu/transform_points.hpp"

#include "commands.hpp"

namespace vqm::cli {
namespace {

bool isLavapipe(const gpu::DeviceInfo& d) {
    auto has = [](const std::string& s, const char* what) {
        return s.find(what) != std::string::npos;
    };
    return d.type == gpu::DeviceType::cpu &&
           (has(d.driverName, "llvmpipe") || has(d.name, "llvmpipe") ||
            has(d.driverName, "lavapipe"));
}

class GpuEngine final : public PointEngine {
  public:
    GpuEngine(gpu::Context context, std::shared_ptr<ValidationSink> sink,
              const EngineOptions& options)
        : context_(std::move(context)),
          sink_(std::move(sink)),
          options_(options),
          name_(gpuDeviceLabel(context_.deviceInfo())) {}

    std::string_view name() const override { return name_; }

    Status transformBatch(const ResolvedChain& chain, std::span<float> xyz) override {
        return run(chain.transformFloat, std::span<const float>(xyz), xyz);
    }

    Status transformBatch(const ResolvedChain& chain, std::span<double> xyz) override {
        const std::size_t n = xyz.size() / 3;
        // The local origin: the centre of the bounding box of the finite points.
        Vec3<double> lo(std::numeric_limits<double>::infinity()), hi(-lo);
        bool any = false;
        for (std::size_t i = 0; i < n; ++i) {
            const Vec3<double> r(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
            if (!std::isfinite(r.x) || !std::isfinite(r.y) || !std::isfinite(r.z)) continue;
            lo = glm::min(lo, r);
            hi = glm::max(hi, r);
            any = true;
        }
        origin_ = any ? lo + (hi - lo) * 0.5 : Vec3<double>(0.0);
        offsets_.resize(xyz.size());
        for (std::size_t i = 0; i < xyz.size(); i += 3)
            for (std::size_t k = 0; k < 3; ++k)
                offsets_[i + k] = static_cast<float>(xyz[i + k] - origin_[static_cast<int>(k)]);
        // The linear part R M, in float, on the device.
        const VQMd& t = chain.transform;
        const VQM linear =
            VQMd(typename VQMd::Unchecked{}, Vec3<double>(0.0), t.q(), t.M()).cast<float>();
        if (auto s = run(linear, std::span<const float>(offsets_), std::span<float>(offsets_)); !s)
            return s;
        const Vec3<double> base = t * origin_;
        for (std::size_t i = 0; i < xyz.size(); i += 3)
            for (std::size_t k = 0; k < 3; ++k)
                xyz[i + k] = base[static_cast<int>(k)] + static_cast<double>(offsets_[i + k]);
        return {};
    }

    double errorBound(const ResolvedChain& chain, Precision precision,
                      const Vec3<double>& r) const override {
        const double base = PointEngine::errorBound(chain, precision, r);
        if (precision == Precision::float32) return base;
        // Float rounding of the offsets and of R M (r - o), then the double terms.
        const double eps = std::numeric_limits<float>::epsilon();
        return 16.0 * eps * chain.normM * glm::length(r - origin_) + base;
    }

    double deviceSeconds() const override { return timed_ ? kernelSeconds_ : -1.0; }

    // One point through the job, so that its pipeline and buffers are made before the first
    // batch is timed. A failure here recurs, and is reported, on the first batch.
    void warmUp() {
        float xyz[3] = {0.0f, 0.0f, 0.0f};
        (void)run(VQM(), std::span<const float>(xyz), std::span<float>(xyz));
        timed_ = false;
        kernelSeconds_ = 0.0;
    }

  private:
    Status run(const VQM& transform, std::span<const float> in, std::span<float> out) {
        TransformPointsJob<float> job;
        job.transform = transform;
        job.input = packed(in);
        job.output = packed(out);
        gpu::TransformPointsOptions options;
        options.form = options_.form == EngineOptions::Form::quaternion
                           ? gpu::TransformForm::quaternion
                           : gpu::TransformForm::affine;
        options.pointsPerInvocation = options_.pointsPerInvocation;
        if (auto s = gpu::run(context_, job, options); !s) return s;
        const gpu::RunStats& st = context_.lastRunStats();
        if (st.timed) {
            timed_ = true;
            kernelSeconds_ += st.kernelSeconds;
        }
        if (sink_ && sink_->count.load() != 0)
            return makeError(Errc::device, "the Vulkan validation layer reported " +
                                               std::to_string(sink_->count.load()) + " message(s)");
        return {};
    }

    gpu::Context context_;
    std::shared_ptr<ValidationSink> sink_;
    EngineOptions options_;
    std::string name_;
    std::vector<float> offsets_;
    Vec3<double> origin_{0.0};
    bool timed_ = false;
    double kernelSeconds_ = 0.0;
};

}  // namespace

std::unique_ptr<PointEngine> makeGpuEngine(gpu::Context context,
                                           std::shared_ptr<ValidationSink> sink,
                                           const EngineOptions& options) {
    auto engine = std::make_unique<GpuEngine>(std::move(context), std::move(sink), options);
    engine->warmUp();
    return engine;
}

Result<gpu::Context> openVulkanContext(std::uint32_t index,
                                       const std::shared_ptr<ValidationSink>& sink,
                                       gpu::ContextOptions o) {
    o.device = gpu::DeviceSelector::byIndex(index);
    if (sink) {
        o.validation = true;
        // The same checks as the in-process GPU tests: synchronization hazards count too.
        o.synchronizationValidation = true;
        o.onValidationMessage = [sink](const gpu::ValidationMessage& m) {
            sink->count.fetch_add(1);
            reportError(sink->errFd, "vulkan validation: " + (m.id.empty() ? "" : m.id + ": ") +
                                         printable(m.text, 400));
        };
    }
    auto context = gpu::Context::create(o);
    if (!context) {
        // One line: the context's messages may list the devices on several.
        std::string message = context.error().message;
        for (char& c : message)
            if (c == '\n') c = ' ';
        return makeError(context.error().code,
                         "cannot open Vulkan device " + std::to_string(index) + ": " + message);
    }
    return context;
}

std::string gpuDeviceLabel(const gpu::DeviceInfo& info) {
    if (isLavapipe(info)) return "lavapipe: " + info.name;
    return std::string("vulkan ") + gpu::deviceTypeName(info.type) + " [" +
           std::to_string(info.index) + "]: " + info.name;
}

}  // namespace vqm::cli
