// A PointEngine that runs a CPU point job in place, batch by batch: the CPU reference
// (TransformPointsJob::run) and the native path (vqm::native::run) are this with their runner.
// The one place where the CLI fills a CPU point job.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "commands.hpp"
#include "vqm/jobs.hpp"

namespace vqm::cli {

// Runner: a type with `static Status run(const TransformPointsJob<T>&)` for float and double;
// every runner allows input and output to be one array.
template <typename Runner>
class CpuJobEngine final : public TypedPointEngine<CpuJobEngine<Runner>> {
  public:
    explicit CpuJobEngine(std::string name) : name_(std::move(name)) {}
    std::string_view name() const override { return name_; }

    template <typename T>
    static Status run(const BasicVQM<T>& transform, std::span<T> xyz) {
        TransformPointsJob<T> job;
        job.transform = transform;
        job.input = packed(std::span<const T>(xyz));
        job.output = packed(xyz);  // in place
        return Runner::run(job);
    }

  private:
    std::string name_;
};

}  // namespace vqm::cli
