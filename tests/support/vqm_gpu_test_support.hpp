// Helpers for the GPU tests: a fixture that opens a context with the Khronos validation layer
// (and its synchronization validation) and fails the test on ANY message the layer sends, and
// float tolerances for comparing GPU results with the CPU reference. Tests only; never installed.
#pragma once

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gpu/context.hpp"
#include "vqm/vqm.hpp"

namespace vqm::test::gpu {

// Messages collected by the debug messenger. Shared with the context's callback so that it
// outlives the context: vkDestroyDevice and vkDestroyInstance may still report.
struct ValidationLog {
    std::mutex mutex;
    std::vector<std::string> messages;

    void add(const vqm::gpu::ValidationMessage& m) {
        std::lock_guard lock(mutex);
        messages.push_back((m.id.empty() ? std::string() : "[" + m.id + "] ") + m.text);
    }
    std::vector<std::string> take() {
        std::lock_guard lock(mutex);
        return std::exchange(messages, {});
    }
};

// Validation on (with synchronization validation), messages into `log`, the pipeline cache in
// the build tree so that tests never write to the user's home.
inline vqm::gpu::ContextOptions validatedOptions(const std::shared_ptr<ValidationLog>& log) {
    vqm::gpu::ContextOptions o;
    o.validation = true;
    o.synchronizationValidation = true;
    o.onValidationMessage = [log](const vqm::gpu::ValidationMessage& m) { log->add(m); };
    o.pipelineCacheDir = std::string(VQM_BINARY_DIR) + "/gpu-test-cache";
    return o;
}

// Opens a validated context per test; TearDown destroys it and fails on any validation message.
// A missing device is a failure with the context's message, never a skip.
class GpuTest : public ::testing::Test {
  protected:
    // Options for the next open(): validatedOptions() plus the test's changes.
    vqm::gpu::ContextOptions options() const { return validatedOptions(log_); }

    vqm::gpu::Context& open(const vqm::gpu::ContextOptions& o) {
        context_.reset();
        auto c = vqm::gpu::Context::create(o);
        if (!c) {
            ADD_FAILURE()
                << "no GPU context (these tests need a Vulkan device, e.g. Mesa lavapipe from "
                   "mesa-vulkan-drivers): "
                << c.error().message;
            throw std::runtime_error("no Vulkan context");  // ends the test; gtest reports it too
        }
        context_.emplace(std::move(*c));
        return *context_;
    }
    vqm::gpu::Context& open() { return open(options()); }

    void closeAndCheck() {
        context_.reset();
        for (const auto& m : log_->take()) ADD_FAILURE() << "validation message: " << m;
    }
    void TearDown() override { closeAndCheck(); }

    std::shared_ptr<ValidationLog> log_ = std::make_shared<ValidationLog>();
    std::optional<vqm::gpu::Context> context_;
};

// Float tolerance of formula (1), GPU vs the float CPU reference.
//
// Each of the two computes u = M r (3 products, 2 sums per component: error <= 3 eps |M| |r|),
// rotates it by GLM's u + 2 (w (q x u) + q x (q x u)) (two cross products and four more
// operations on values bounded by |u| for a unit q: about 10 eps |u|), and adds v (eps (|u|+|v|)).
// So each is within about 14 eps (|M| |r| + |v|) of the exact value, with |M| the Frobenius norm
// (an upper bound of the spectral norm), and the two differ by at most twice that. The affine
// form multiplies by [R M | v] rounded once on the host (about 6 eps |M|) and sums three
// products and v: it fits the same bound. kPointUlps = 32 is that bound, rounded up; FMA
// contraction on the device only lowers the error. (Measured on lavapipe over the suite's
// random inputs: at most 2.9 eps (|M| |r| + |v|), so the bound has a 10x margin, and a
// deliberate 1e-4 relative error in the shader's rotation fails every quaternion test.)
inline constexpr double kPointUlps = 32.0;

inline double frobenius(const Mat3<float>& M) {
    double s = 0.0;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) s += double(M[c][r]) * double(M[c][r]);
    return std::sqrt(s);
}

inline double pointTolerance(const VQM& t, const Vec3<float>& r) {
    return kPointUlps * double(FLT_EPSILON) *
           (frobenius(t.M()) * glm::length(Vec3<double>(r)) + glm::length(Vec3<double>(t.v())));
}

// Normals: m = N n (N = R M^-T, the same float matrix on both sides) then m / |m|. The product's
// error is about 3 eps |N| |n|; normalising divides by |m|, so relative to the unit result the
// error is about 3 eps |N| |n| / |m| plus a few eps for the length and the division (GLSL's
// length() and division are correctly rounded to within 2-3 ulp). Twice that, rounded up.
// (Measured on lavapipe: below 1 eps (|N| |n| / |N n| + 1).)
inline constexpr double kNormalUlps = 16.0;

inline double normalTolerance(const Mat3<float>& N, const Vec3<float>& n) {
    const Vec3<double> m = Mat3<double>(N) * Vec3<double>(n);
    return kNormalUlps * double(FLT_EPSILON) *
           (frobenius(N) * glm::length(Vec3<double>(n)) / glm::length(m) + 1.0);
}

// A fast fixed-seed generator for large inputs (splitmix64): std::uniform_real_distribution is
// too slow for the 12-million-point test.
class FastRandom {
  public:
    explicit FastRandom(std::uint64_t seed) : s_(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (s_ += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    // Uniform in [lo, hi).
    float uniform(float lo, float hi) {
        return lo + (hi - lo) * static_cast<float>(next() >> 40) * (1.0f / 16777216.0f);
    }

  private:
    std::uint64_t s_;
};

}  // namespace vqm::test::gpu
