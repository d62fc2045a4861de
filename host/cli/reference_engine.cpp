// The CPU reference engine (vqm::TransformPointsJob) and the default --verify bound of every
// engine (commands.hpp).
#include <cmath>
#include <limits>
#include <memory>

#include "commands.hpp"
#include "cpu_job_engine.hpp"
#include "vqm/jobs.hpp"

namespace vqm::cli {
double PointEngine::errorBound(const ResolvedChain& chain, Precision precision,
                               const Vec3<double>& r) const {
    const double eps = precision == Precision::float32 ? std::numeric_limits<float>::epsilon()
                                                       : std::numeric_limits<double>::epsilon();
    return 16.0 * eps * (chain.normV + chain.normM * glm::length(r));
}

namespace {

struct ReferenceRunner {
    template <typename T>
    static Status run(const TransformPointsJob<T>& job) {
        return job.run();
    }
};

}  // namespace

std::unique_ptr<PointEngine> makeCpuReferenceEngine() {
    return std::make_unique<CpuJobEngine<ReferenceRunner>>("cpu reference");
}

}  // namespace vqm::cli
