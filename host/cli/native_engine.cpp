// The native CPU engine: vqm::native::TransformPointsJob, in place.
#include <string>

#include "cpu_job_engine.hpp"
#include "engines.hpp"
#include "vqm/native.hpp"

namespace vqm::cli {

std::unique_ptr<PointEngine> makeNativeEngine() {
    return std::make_unique<CpuJobEngine<native::TransformPointsJob>>(
        std::string("cpu native (") + native::pathName(native::bestPath()) + "), " +
        std::to_string(native::defaultPool().threadCount()) + " threads");
}

}  // namespace vqm::cli
