// The CPU reference engine (vqm::TransformPointsJob) and the default --verify bound of every
// engine (commands.hpp).
#include <cmath>
#include <limits>
#include <memory>

#include "commands.hpp"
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

}  // namespace

double PointEngine::errorBound(const ResolvedChain& chain, Precision precision,
                               const Vec3<double>& r) const {
    const double eps = precision == Precision::float32 ? std::numeric_limits<float>::epsilon()
                                                       : std::numeric_limits<double>::epsilon();
    return 16.0 * eps * (chain.normV + chain.normM * glm::length(r));
}

std::unique_ptr<PointEngine> makeCpuReferenceEngine() {
    return std::make_unique<CpuReferenceEngine>();
}

}  // namespace vqm::cli
