// The native CPU engine: vqm::native::run of a TransformPointsJob, in place.
#include <string>

#include "cpu_job_engine.hpp"
#include "engines.hpp"
#include "vqm/native.hpp"

namespace vqm::cli {
namespace {

struct NativeRunner {
    template <typename T>
    static Status run(const TransformPointsJob<T>& job) {
        return native::run(job);
    }
};

}  // namespace

std::unique_ptr<PointEngine> makeNativeEngine() {
    return std::make_unique<CpuJobEngine<NativeRunner>>(
        std::string("cpu native (") + native::pathName(native::bestPath()) + "), " +
        std::to_string(native::defaultPool().threadCount()) + " threads");
}

}  // namespace vqm::cli
