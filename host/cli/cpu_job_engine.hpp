// A PointEngine that runs a CPU job in place, batch by batch: the CPU reference
// (vqm::TransformPointsJob) and the native path (vqm::native::TransformPointsJob) are this with
// their job. The one place where the CLI fills a CPU point job.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <utility>

#include "commands.hpp"
#include "vqm/jobs.hpp"

namespace vqm::cli {

// Job<T>: a job with transform, input and output (packed spans) and run(), which allows input
// and output to be one array.
template <template <typename> class Job>
class CpuJobEngine final : public TypedPointEngine<CpuJobEngine<Job>> {
  public:
    explicit CpuJobEngine(std::string name) : name_(std::move(name)) {}
    std::string_view name() const override { return name_; }

    template <typename T>
    static Status run(const BasicVQM<T>& transform, std::span<T> xyz) {
        Job<T> job;
        job.transform = transform;
        job.input = packed(std::span<const T>(xyz));
        job.output = packed(xyz);  // in place
        return job.run();
    }

  private:
    std::string name_;
};

}  // namespace vqm::cli
