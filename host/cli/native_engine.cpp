// The native CPU engine: vqm::native::run of a TransformPointsJob, in place.
#include <string>

#include "engines.hpp"
#include "vqm/native.hpp"

namespace vqm::cli {
namespace {

class NativeEngine final : public PointEngine {
  public:
    NativeEngine()
        : name_(std::string("cpu native (") + native::pathName(native::bestPath()) + "), " +
                std::to_string(native::defaultPool().threadCount()) + " threads") {}
    std::string_view name() const override { return name_; }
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
        job.output = packed(xyz);  // in place, as the reference allows
        return native::run(job);
    }
    std::string name_;
};

}  // namespace

std::unique_ptr<PointEngine> makeNativeEngine() {
    return std::make_unique<NativeEngine>();
}

}  // namespace vqm::cli
