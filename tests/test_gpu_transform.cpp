// vqm::gpu::run of vqm::TransformPointsJob<float> against the CPU reference (job.run()) on random
// inputs: tail sizes around the workgroup, a large prime, an input larger than one binding, both
// forms, both memory paths (direct and forced staging), both layouts, normals, strides, and
// every invalid input. Validation is on and any message fails the test (GpuTest::TearDown).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/gpu/context.hpp"
#include "vqm/gpu/transform_points.hpp"
#include "vqm/jobs.hpp"
#include "vqm_gpu_test_support.hpp"
#include "vqm_test_support.hpp"

namespace {

using namespace vqm;
using vqm::gpu::Context;
using vqm::gpu::TransformForm;
using vqm::test::gpu::FastRandom;
using vqm::test::gpu::GpuTest;
using vqm::test::gpu::normalTolerance;
using vqm::test::gpu::pointTolerance;

constexpr float kSentinel = 12345.5f;  // in record fields the job must not touch

// A transform with non-uniform scale: a general M (about half of them mirror, det < 0) or a
// diagonal with one negative entry.
VQM randomTransform(vqm::test::Random& rng, bool generalM) {
    if (generalM) return rng.vqm(true).cast<float>();
    Mat3<double> M = rng.diagonalScale(0.25, 3.0);
    M[1][1] = -M[1][1];
    return VQMd(rng.vec(-5.0, 5.0), rng.unitQuat(), M).cast<float>();
}

// n records of `stride` floats: x, y, z in [-lo, hi), other fields kSentinel.
std::vector<float> randomPoints(std::size_t n, std::size_t stride, FastRandom& rng,
                                float range = 100.0f) {
    std::vector<float> p(n * stride, kSentinel);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t k = 0; k < 3; ++k) p[i * stride + k] = rng.uniform(-range, range);
    return p;
}

std::vector<float> randomNormals(std::size_t n, std::size_t stride, FastRandom& rng) {
    std::vector<float> p(n * stride, kSentinel);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3<float> v;
        do v = {rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)};
        while (glm::length(v) < 0.1f);
        v = glm::normalize(v);
        for (int k = 0; k < 3; ++k) p[i * stride + k] = v[k];
    }
    return p;
}

Vec3<float> at(const std::vector<float>& a, std::size_t stride, std::size_t i) {
    return {a[i * stride], a[i * stride + 1], a[i * stride + 2]};
}

// Every GPU point within pointTolerance() of the CPU's, and every other field untouched.
void expectPointsClose(const VQM& t, const std::vector<float>& in, std::size_t inStride,
                       const std::vector<float>& gpu, const std::vector<float>& cpu,
                       std::size_t outStride, std::size_t n) {
    ASSERT_EQ(gpu.size(), cpu.size());
    double worst = 0.0;
    std::size_t worstAt = 0, bad = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3<float> g = at(gpu, outStride, i), c = at(cpu, outStride, i);
        const double tol = pointTolerance(t, at(in, inStride, i));
        for (int k = 0; k < 3; ++k) {
            const double ratio = std::abs(double(g[k]) - double(c[k])) / tol;
            if (!(ratio <= 1.0)) ++bad;
            if (!(ratio <= worst)) {
                worst = ratio;
                worstAt = i;
            }
        }
        for (std::size_t k = 3; k < outStride; ++k)
            if (gpu[i * outStride + k] != cpu[i * outStride + k]) ++bad;
    }
    EXPECT_EQ(bad, 0u) << "worst |gpu - cpu| / tolerance = " << worst << " at point " << worstAt
                       << ": gpu (" << at(gpu, outStride, worstAt).x << ", "
                       << at(gpu, outStride, worstAt).y << ", " << at(gpu, outStride, worstAt).z
                       << ") cpu (" << at(cpu, outStride, worstAt).x << ", "
                       << at(cpu, outStride, worstAt).y << ", " << at(cpu, outStride, worstAt).z
                       << ")";
}

// GPU normals against R M^-T formed in double here (glm::inverse, not the host normalMatrix()
// the job uploads). The host rounds N = R M^-T to float: forming M^-1 (adjugate over det) and
// the product with R leaves each entry within a few eps kappa(M) |N| of the exact one, with
// kappa(M) = |M|_F |M^-1|_F; the shader then adds the error of normalTolerance(). So
// |gpu - exact| <= kExactNormalUlps eps (kappa(M) |N| |n| / |N n| + 1), with |N| the Frobenius
// norm of the exact N. kappa_F >= 3 already covers the few eps of each step, so one eps per unit
// is the bound: on lavapipe over this file's inputs the largest |gpu - exact| was 0.27 of it
// (3.7x margin), and normals by M instead of M^-T fail it by orders of magnitude.
constexpr double kExactNormalUlps = 1.0;

void expectNormalsExact(const VQM& t, const std::vector<float>& in, std::size_t inStride,
                        const std::vector<float>& gpu, std::size_t outStride, std::size_t n) {
    const Mat3<double> M(t.M()), Minv = glm::inverse(M);
    const Mat3<double> N =
        glm::mat3_cast(glm::normalize(Quat<double>(t.q()))) * glm::transpose(Minv);
    const auto frob = [](const Mat3<double>& A) {
        double s = 0.0;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) s += A[c][r] * A[c][r];
        return std::sqrt(s);
    };
    const double kappa = frob(M) * frob(Minv), normN = frob(N);
    std::size_t bad = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3<double> r(at(in, inStride, i)), m = N * r;
        const Vec3<double> want = m / glm::length(m);
        const double tol = kExactNormalUlps * double(FLT_EPSILON) *
                           (kappa * normN * glm::length(r) / glm::length(m) + 1.0);
        const Vec3<float> g = at(gpu, outStride, i);
        for (int k = 0; k < 3; ++k) {
            const double ratio = std::abs(double(g[k]) - want[k]) / tol;
            worst = std::max(worst, ratio);
            if (!(ratio <= 1.0)) ++bad;
        }
    }
    EXPECT_EQ(bad, 0u) << "worst normal |gpu - exact| / tolerance = " << worst;
}

void expectNormalsClose(const VQM& t, const std::vector<float>& in, std::size_t inStride,
                        const std::vector<float>& gpu, const std::vector<float>& cpu,
                        std::size_t outStride, std::size_t n) {
    const Mat3<float> N = normalMatrix(t).value();
    std::size_t bad = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const double tol = normalTolerance(N, at(in, inStride, i));
        const Vec3<float> g = at(gpu, outStride, i), c = at(cpu, outStride, i);
        for (int k = 0; k < 3; ++k) {
            const double ratio = std::abs(double(g[k]) - double(c[k])) / tol;
            worst = std::max(worst, ratio);
            if (!(ratio <= 1.0)) ++bad;
        }
        for (std::size_t k = 3; k < outStride; ++k)
            if (gpu[i * outStride + k] != cpu[i * outStride + k]) ++bad;
    }
    EXPECT_EQ(bad, 0u) << "worst normal |gpu - cpu| / tolerance = " << worst;
    expectNormalsExact(t, in, inStride, gpu, outStride, n);
}

// ---------------------------------------------------------------------------------------------
// The matrix: form x layout x memory path, each over the tail sizes and a large prime.

struct Case {
    TransformForm form;
    std::size_t stride;  // 3 packed, 4 vec4
    bool staging;
};

std::string describe(const Case& c) {
    return std::string(c.form == TransformForm::affine ? "affine" : "quaternion") +
           (c.stride == 4 ? "_vec4" : "_packed") + (c.staging ? "_staging" : "_direct");
}
std::string caseName(const ::testing::TestParamInfo<Case>& info) {
    return describe(info.param);
}
// gtest prints parameters with this instead of their bytes.
void PrintTo(const Case& c, std::ostream* os) {
    *os << describe(c);
}

class gpu_transform_cases : public GpuTest, public ::testing::WithParamInterface<Case> {
  protected:
    Context& openCase() {
        auto o = options();
        o.forceStaging = GetParam().staging;
        Context& ctx = open(o);
        EXPECT_EQ(ctx.directMemory(), !GetParam().staging && ctx.deviceInfo().unifiedMemory);
        return ctx;
    }
};

TEST_P(gpu_transform_cases, MatchesTheCpuReferenceOnTailSizesAndALargePrime) {
    Context& ctx = openCase();
    const std::size_t wg = ctx.workgroupSize();
    const std::size_t stride = GetParam().stride;
    vqm::test::Random rng(1234 + stride);
    FastRandom frng(99 + stride);
    for (std::size_t n :
         {std::size_t(0), std::size_t(1), wg - 1, wg, wg + 1, std::size_t(1'000'003)}) {
        for (bool generalM : {false, true}) {
            SCOPED_TRACE("n = " + std::to_string(n) + (generalM ? ", general M" : ", diagonal M"));
            const VQM t = randomTransform(rng, generalM);
            const auto in = randomPoints(n, stride, frng);
            std::vector<float> gpuOut(n * stride, kSentinel), cpuOut(n * stride, kSentinel);

            vqm::TransformPointsJob<float> cpu{
                t, {in.data(), n, stride}, {cpuOut.data(), n, stride}, {}, {}};
            ASSERT_TRUE(cpu.run());
            vqm::TransformPointsJob<float> job;
            job.transform = t;
            job.input = {in.data(), n, stride};
            job.output = {gpuOut.data(), n, stride};
            const Status s = vqm::gpu::run(ctx, job, {GetParam().form});
            ASSERT_TRUE(s) << s.error().message;
            expectPointsClose(t, in, stride, gpuOut, cpuOut, stride, n);

            const auto& stats = ctx.lastRunStats();
            EXPECT_EQ(stats.staged, !ctx.directMemory());
            if (n == 0) {
                EXPECT_EQ(stats.chunks, 0u);
                EXPECT_EQ(stats.dispatches, 0u);
            } else {
                EXPECT_GE(stats.chunks, 1u);
                EXPECT_EQ(stats.dispatches, stats.chunks);
                if (stats.timed) {
                    EXPECT_GT(stats.kernelSeconds, 0.0);
                }
            }
        }
    }
}

TEST_P(gpu_transform_cases, NormalsMatchTheCpuReference) {
    Context& ctx = openCase();
    const std::size_t stride = GetParam().stride;
    vqm::test::Random rng(77);
    FastRandom frng(5);
    const std::size_t n = 10'007;
    for (bool generalM : {false, true}) {
        const VQM t = randomTransform(rng, generalM);
        const auto in = randomPoints(n, stride, frng);
        const auto nin = randomNormals(n, stride, frng);
        std::vector<float> gpuOut(n * stride, kSentinel), cpuOut(n * stride, kSentinel);
        std::vector<float> gpuN(n * stride, kSentinel), cpuN(n * stride, kSentinel);
        vqm::TransformPointsJob<float> cpu{t,
                                           {in.data(), n, stride},
                                           {cpuOut.data(), n, stride},
                                           {nin.data(), n, stride},
                                           {cpuN.data(), n, stride}};
        ASSERT_TRUE(cpu.run());
        vqm::TransformPointsJob<float> job;
        job.transform = t;
        job.input = {in.data(), n, stride};
        job.output = {gpuOut.data(), n, stride};
        job.normalsIn = {nin.data(), n, stride};
        job.normalsOut = {gpuN.data(), n, stride};
        const Status s = vqm::gpu::run(ctx, job, {GetParam().form});
        ASSERT_TRUE(s) << s.error().message;
        expectPointsClose(t, in, stride, gpuOut, cpuOut, stride, n);
        expectNormalsClose(t, nin, stride, gpuN, cpuN, stride, n);
    }
}

// Lowered limits cut even small inputs into many chunks, so the ring of slots is reused over
// and over (the streaming schedule), and the dispatch limit, not the binding, decides the
// chunk in the second round.
TEST_P(gpu_transform_cases, ManyChunksThroughTheRing) {
    const std::size_t stride = GetParam().stride;
    vqm::test::Random rng(4242);
    FastRandom frng(17);
    const std::size_t n = 100'003;
    for (int round = 0; round < 2; ++round) {
        auto o = options();
        o.forceStaging = GetParam().staging;
        o.maxBindingBytes = round == 0 ? 4096 : 0;
        o.maxGroupsPerDispatch = round == 0 ? 0 : 3;
        o.workgroupSize = 64;
        Context& ctx = open(o);
        // Whole invocations per chunk: the default points per invocation divides each chunk.
        const std::size_t ppi = vqm::gpu::defaultPointsPerInvocation(ctx.deviceInfo());
        const std::size_t perChunk =
            round == 0 ? 4096 / (stride * sizeof(float)) / ppi * ppi : 3 * 64 * ppi;
        const VQM t = randomTransform(rng, true);
        const auto in = randomPoints(n, stride, frng);
        const auto nin = randomNormals(n, 3, frng);
        std::vector<float> gpuOut(n * stride, kSentinel), cpuOut(n * stride, kSentinel);
        std::vector<float> gpuN(n * 3, kSentinel), cpuN(n * 3, kSentinel);
        vqm::TransformPointsJob<float> cpu{t,
                                           {in.data(), n, stride},
                                           {cpuOut.data(), n, stride},
                                           {nin.data(), n, 3},
                                           {cpuN.data(), n, 3}};
        ASSERT_TRUE(cpu.run());
        const vqm::TransformPointsJob<float> job{t,
                                                 {in.data(), n, stride},
                                                 {gpuOut.data(), n, stride},
                                                 {nin.data(), n, 3},
                                                 {gpuN.data(), n, 3}};
        const Status s = vqm::gpu::run(ctx, job, {GetParam().form});
        ASSERT_TRUE(s) << s.error().message;
        expectPointsClose(t, in, stride, gpuOut, cpuOut, stride, n);
        expectNormalsClose(t, nin, 3, gpuN, cpuN, 3, n);
        // Normals (12 bytes) share the chunk: with vec4 points the 16-byte points decide.
        EXPECT_EQ(ctx.lastRunStats().chunks, (n + perChunk - 1) / perChunk) << "round " << round;
        closeAndCheck();
    }
}

INSTANTIATE_TEST_SUITE_P(gpu, gpu_transform_cases,
                         ::testing::Values(Case{TransformForm::quaternion, 3, false},
                                           Case{TransformForm::quaternion, 3, true},
                                           Case{TransformForm::quaternion, 4, false},
                                           Case{TransformForm::quaternion, 4, true},
                                           Case{TransformForm::affine, 3, false},
                                           Case{TransformForm::affine, 3, true},
                                           Case{TransformForm::affine, 4, false},
                                           Case{TransformForm::affine, 4, true}),
                         caseName);

// ---------------------------------------------------------------------------------------------
// Points per invocation: every variant of the shader over the sizes where its full groups and
// its one-at-a-time tail meet (0, 1, wg - 1, wg, wg + 1, a prime, counts one to three short of
// a whole invocation and of a whole workgroup of invocations), and chunk sizes that the host
// must round to whole invocations. Each result is compared with the CPU reference and, bit for
// bit, with the one-point-per-invocation kernel.

struct PpiCase {
    std::uint32_t ppi;
    std::size_t stride;
    bool staging;
};

std::string describePpi(const PpiCase& c) {
    return "ppi" + std::to_string(c.ppi) + (c.stride == 4 ? "_vec4" : "_packed") +
           (c.staging ? "_staging" : "_direct");
}
void PrintTo(const PpiCase& c, std::ostream* os) {
    *os << describePpi(c);
}

class gpu_transform_ppi : public GpuTest, public ::testing::WithParamInterface<PpiCase> {
  protected:
    // Runs `job` with the case's ppi and with ppi 1, checks both against the CPU and each other.
    void check(Context& ctx, const VQM& t, std::size_t n, bool normals, FastRandom& frng) {
        const std::size_t stride = GetParam().stride;
        const auto in = randomPoints(n, stride, frng);
        const auto nin = randomNormals(n, stride, frng);
        std::vector<float> g(n * stride, kSentinel), one = g, c = g, gn = g, onen = g, cn = g;
        vqm::TransformPointsJob<float> cpu{
            t, {in.data(), n, stride}, {c.data(), n, stride}, {}, {}};
        if (normals) {
            cpu.normalsIn = {nin.data(), n, stride};
            cpu.normalsOut = {cn.data(), n, stride};
        }
        ASSERT_TRUE(cpu.run());
        for (TransformForm form : {TransformForm::quaternion, TransformForm::affine}) {
            SCOPED_TRACE(form == TransformForm::affine ? "affine" : "quaternion");
            // The case's ppi last, so that lastRunStats() is its run.
            for (std::uint32_t ppi : {1u, GetParam().ppi}) {
                auto& out = ppi == 1 ? one : g;
                auto& nout = ppi == 1 ? onen : gn;
                std::fill(out.begin(), out.end(), kSentinel);
                std::fill(nout.begin(), nout.end(), kSentinel);
                vqm::TransformPointsJob<float> job{
                    t, {in.data(), n, stride}, {out.data(), n, stride}, {}, {}};
                if (normals) {
                    job.normalsIn = {nin.data(), n, stride};
                    job.normalsOut = {nout.data(), n, stride};
                }
                const Status s = vqm::gpu::run(ctx, job, {form, ppi});
                ASSERT_TRUE(s) << s.error().message;
                expectPointsClose(t, in, stride, out, c, stride, n);
                if (normals) expectNormalsClose(t, nin, stride, nout, cn, stride, n);
            }
            EXPECT_EQ(g, one) << "ppi " << GetParam().ppi << " differs from ppi 1";
            if (normals) {
                EXPECT_EQ(gn, onen);
            }
        }
    }
};

TEST_P(gpu_transform_ppi, TailsAroundInvocationsAndWorkgroups) {
    auto o = options();
    o.forceStaging = GetParam().staging;
    o.workgroupSize = 64;
    Context& ctx = open(o);
    const std::size_t wg = ctx.workgroupSize(), p = GetParam().ppi;
    ASSERT_EQ(wg, 64u);
    vqm::test::Random rng(600 + p);
    FastRandom frng(700 + p);
    std::vector<std::size_t> sizes = {
        0,         1,     2,          3,          5,      wg - 1,     wg,         wg + 1,
        p - 1 + 4, p + 1, wg * p - 3, wg * p - 1, wg * p, wg * p + 1, wg * p + 2, 100'003};
    for (std::size_t n : sizes) {
        for (bool normals : {false, true}) {
            SCOPED_TRACE("n = " + std::to_string(n) + (normals ? ", normals" : ""));
            check(ctx, randomTransform(rng, true), n, normals, frng);
            if (HasFatalFailure()) return;
        }
    }
}

// Chunks the host must round down to whole invocations (a 4096-byte binding holds 341 packed
// points), dispatch-limited chunks, and a binding smaller than one invocation's points.
TEST_P(gpu_transform_ppi, ChunkBoundariesStayOnWholeInvocations) {
    const std::size_t stride = GetParam().stride, p = GetParam().ppi;
    vqm::test::Random rng(800 + p);
    FastRandom frng(900 + p);
    struct Limits {
        std::uint64_t binding;
        std::uint32_t groups;
        std::size_t n;
    };
    for (Limits l : {Limits{4096, 0, 20'011}, Limits{0, 3, 20'011}, Limits{16, 0, 101},
                     Limits{4096 + 48, 0, 1'367}}) {
        SCOPED_TRACE("binding " + std::to_string(l.binding) + ", groups " +
                     std::to_string(l.groups) + ", n " + std::to_string(l.n));
        auto o = options();
        o.forceStaging = GetParam().staging;
        o.workgroupSize = 64;
        o.maxBindingBytes = l.binding;
        o.maxGroupsPerDispatch = l.groups;
        Context& ctx = open(o);
        check(ctx, randomTransform(rng, true), l.n, true, frng);
        if (HasFatalFailure()) return;
        // Chunks of whole invocations (the last excepted), as many as that allows.
        std::size_t perChunk = l.binding != 0 ? l.binding / (stride * sizeof(float)) : 3 * 64 * p;
        if (perChunk > p) perChunk -= perChunk % p;
        EXPECT_EQ(ctx.lastRunStats().chunks, (l.n + perChunk - 1) / perChunk);
        closeAndCheck();
    }
}

std::vector<PpiCase> ppiCases() {
    std::vector<PpiCase> cases;
    for (std::uint32_t ppi : {4u, 8u, 16u})
        for (std::size_t stride : {std::size_t(3), std::size_t(4)})
            for (bool staging : {false, true}) cases.push_back({ppi, stride, staging});
    return cases;
}

std::string ppiCaseName(const ::testing::TestParamInfo<PpiCase>& param) {
    return describePpi(param.param);
}

INSTANTIATE_TEST_SUITE_P(gpu, gpu_transform_ppi, ::testing::ValuesIn(ppiCases()), ppiCaseName);

// ---------------------------------------------------------------------------------------------

class gpu_transform : public GpuTest {};

// About 12 million packed points, 144 MB: more than lavapipe's 128 MiB maxStorageBufferRange,
// with a chunk budget large enough that the binding limit is what cuts the input.
TEST_F(gpu_transform, InputLargerThanOneBinding) {
    auto o = options();
    o.chunkBytes = std::size_t(1) << 30;
    Context& ctx = open(o);
    const std::size_t n = 12'000'000;
    ASSERT_GT(n * 3 * sizeof(float), ctx.maxBindingBytes());
    vqm::test::Random rng(8);
    FastRandom frng(9);
    const VQM t = randomTransform(rng, true);
    const auto in = randomPoints(n, 3, frng);
    std::vector<float> gpuOut(n * 3), cpuOut(n * 3);
    ASSERT_TRUE((vqm::TransformPointsJob<float>{
        t, packed(std::span<const float>(in)), packed(std::span<float>(cpuOut)), {}, {}}
                     .run()));
    vqm::TransformPointsJob<float> job;
    job.transform = t;
    job.input = packed(std::span<const float>(in));
    job.output = packed(std::span<float>(gpuOut));
    const Status s = vqm::gpu::run(ctx, job);
    ASSERT_TRUE(s) << s.error().message;
    expectPointsClose(t, in, 3, gpuOut, cpuOut, 3, n);
    const auto& stats = ctx.lastRunStats();
    const std::size_t perBinding = ctx.maxBindingBytes() / 12;
    EXPECT_EQ(stats.chunks, (n + perBinding - 1) / perBinding);
    EXPECT_GE(stats.chunks, 2u);
}

// The two forms compute formula (1) in different orders; they agree within float rounding.
TEST_F(gpu_transform, QuaternionAndAffineFormsAgree) {
    Context& ctx = open();
    vqm::test::Random rng(31);
    FastRandom frng(32);
    const std::size_t n = 50'000;
    for (int k = 0; k < 4; ++k) {
        const VQM t = randomTransform(rng, k % 2 == 0);
        const auto in = randomPoints(n, 3, frng);
        std::vector<float> q(n * 3), a(n * 3);
        vqm::TransformPointsJob<float> job{
            t, packed(std::span<const float>(in)), packed(std::span<float>(q)), {}, {}};
        ASSERT_TRUE(vqm::gpu::run(ctx, job, {TransformForm::quaternion}));
        job.output = packed(std::span<float>(a));
        ASSERT_TRUE(vqm::gpu::run(ctx, job, {TransformForm::affine}));
        expectPointsClose(t, in, 3, a, q, 3, n);
        EXPECT_NE(a, q) << "the forms should differ somewhere by rounding (else one is not used)";
    }
}

TEST_F(gpu_transform, IdentityIsExact) {
    Context& ctx = open();
    FastRandom frng(1);
    const std::size_t n = 4099;
    const auto in = randomPoints(n, 3, frng, 1e6f);
    for (TransformForm form : {TransformForm::quaternion, TransformForm::affine}) {
        std::vector<float> out(n * 3);
        const vqm::TransformPointsJob<float> job{
            VQM(), packed(std::span<const float>(in)), packed(std::span<float>(out)), {}, {}};
        ASSERT_TRUE(vqm::gpu::run(ctx, job, {form}));
        EXPECT_EQ(out, in);
    }
}

// The normal example of MATH.md 3.10: M = diag(2, 1, 1), the plane x = y.
TEST_F(gpu_transform, NormalOfMathMdExample) {
    Context& ctx = open();
    const VQM t(Vec3<float>(0.0f), quatWXYZ(1.0f, 0.0f, 0.0f, 0.0f),
                diagonal(Vec3<float>(2.0f, 1.0f, 1.0f)));
    const float h = std::sqrt(0.5f);
    std::vector<float> p = {0, 0, 0}, n = {h, -h, 0}, po(3), no(3);
    const vqm::TransformPointsJob<float> job{
        t, packed(std::span<const float>(p)), packed(std::span<float>(po)),
        packed(std::span<const float>(n)), packed(std::span<float>(no))};
    ASSERT_TRUE(vqm::gpu::run(ctx, job));
    EXPECT_NEAR(no[0], 0.4472136f, 1e-6f);
    EXPECT_NEAR(no[1], -0.8944272f, 1e-6f);
    EXPECT_NEAR(no[2], 0.0f, 1e-6f);
}

// Strides: other strides are gathered on the host; mixed strides; in place (the vec4 w and
// every other field survive); the output's extra fields are never written.
TEST_F(gpu_transform, StridesMixedAndInPlace) {
    for (bool staging : {false, true}) {
        SCOPED_TRACE(staging ? "staging" : "direct");
        auto o = options();
        o.forceStaging = staging;
        Context& ctx = open(o);
        vqm::test::Random rng(3);
        FastRandom frng(4);
        const std::size_t n = 3001;
        const VQM t = randomTransform(rng, true);
        struct Strides {
            std::size_t in, out;
        };
        for (Strides s :
             {Strides{5, 5}, Strides{3, 4}, Strides{4, 3}, Strides{7, 3}, Strides{3, 6}}) {
            SCOPED_TRACE("strides " + std::to_string(s.in) + " -> " + std::to_string(s.out));
            const auto in = randomPoints(n, s.in, frng);
            const auto nin = randomNormals(n, s.in, frng);
            std::vector<float> g(n * s.out, kSentinel), c(n * s.out, kSentinel);
            std::vector<float> gn(n * s.out, kSentinel), cn(n * s.out, kSentinel);
            vqm::TransformPointsJob<float> cpu{t,
                                               {in.data(), n, s.in},
                                               {c.data(), n, s.out},
                                               {nin.data(), n, s.in},
                                               {cn.data(), n, s.out}};
            ASSERT_TRUE(cpu.run());
            const vqm::TransformPointsJob<float> job{t,
                                                     {in.data(), n, s.in},
                                                     {g.data(), n, s.out},
                                                     {nin.data(), n, s.in},
                                                     {gn.data(), n, s.out}};
            const Status st = vqm::gpu::run(ctx, job);
            ASSERT_TRUE(st) << st.error().message;
            expectPointsClose(t, in, s.in, g, c, s.out, n);
            expectNormalsClose(t, nin, s.in, gn, cn, s.out, n);
        }
        for (std::size_t stride : {3u, 4u, 5u}) {
            SCOPED_TRACE("in place, stride " + std::to_string(stride));
            auto in = randomPoints(n, stride, frng);
            for (std::size_t i = 0; i < n; ++i)
                for (std::size_t k = 3; k < stride; ++k)
                    in[i * stride + k] = float(i) + 0.25f * float(k);
            auto nin = randomNormals(n, stride, frng);
            const auto original = in, originalN = nin;
            auto c = in, cn = nin;
            vqm::TransformPointsJob<float> cpu{t,
                                               {c.data(), n, stride},
                                               {c.data(), n, stride},
                                               {cn.data(), n, stride},
                                               {cn.data(), n, stride}};
            ASSERT_TRUE(cpu.run());
            const vqm::TransformPointsJob<float> job{t,
                                                     {in.data(), n, stride},
                                                     {in.data(), n, stride},
                                                     {nin.data(), n, stride},
                                                     {nin.data(), n, stride}};
            ASSERT_TRUE(vqm::gpu::run(ctx, job));
            expectPointsClose(t, original, stride, in, c, stride, n);
            expectNormalsClose(t, originalN, stride, nin, cn, stride, n);
        }
        closeAndCheck();
    }
}

// The last record of a vec4 array may end at its z: the job must not read or write past it.
TEST_F(gpu_transform, Vec4ArrayEndingAtTheLastZ) {
    Context& ctx = open();
    const std::size_t n = 1000;
    FastRandom frng(2);
    auto in = randomPoints(n, 4, frng);
    in.resize(in.size() - 1);  // extent() = (n - 1) * 4 + 3
    std::vector<float> out((n - 1) * 4 + 3, kSentinel), cpuOut = out;
    const VQM t(Vec3<float>(1, 2, 3), quatWXYZ(0.5f, 0.5f, 0.5f, 0.5f),
                diagonal(Vec3<float>(2, 3, 4)));
    ASSERT_TRUE((
        vqm::TransformPointsJob<float>{t, {in.data(), n, 4}, {cpuOut.data(), n, 4}, {}, {}}.run()));
    const vqm::TransformPointsJob<float> job{t, {in.data(), n, 4}, {out.data(), n, 4}, {}, {}};
    ASSERT_TRUE(vqm::gpu::run(ctx, job));
    for (std::size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(out[i * 4 + k], cpuOut[i * 4 + k], pointTolerance(t, at(in, 4, i))) << i;
    EXPECT_EQ(out[(n - 2) * 4 + 3], kSentinel);
}

TEST_F(gpu_transform, NonFinitePassesThroughLikeOnTheCpu) {
    Context& ctx = open();
    const float nan = std::numeric_limits<float>::quiet_NaN(),
                inf = std::numeric_limits<float>::infinity();
    std::vector<float> in = {nan, 0, 0, 1, 2, 3, inf, 0, 0}, out(9), ref(9);
    const VQM t(Vec3<float>(1, 0, 0), quatWXYZ(1.0f, 0.0f, 0.0f, 0.0f),
                diagonal(Vec3<float>(2, 1, 1)));
    ASSERT_TRUE((vqm::TransformPointsJob<float>{
        t, packed(std::span<const float>(in)), packed(std::span<float>(ref)), {}, {}}
                     .run()));
    const vqm::TransformPointsJob<float> job{
        t, packed(std::span<const float>(in)), packed(std::span<float>(out)), {}, {}};
    ASSERT_TRUE(vqm::gpu::run(ctx, job));
    for (std::size_t i = 0; i < 9; ++i) {
        EXPECT_EQ(std::isnan(out[i]), std::isnan(ref[i])) << i;
        if (!std::isnan(ref[i])) {
            EXPECT_EQ(out[i], ref[i]) << i;
        }
    }
}

// Every invalid job: the GPU job refuses what the CPU job refuses, with the same code, and
// leaves the outputs untouched.
TEST_F(gpu_transform, InvalidJobsAreRefusedLikeOnTheCpu) {
    Context& ctx = open();
    std::vector<float> in(30, 1.0f), out(30, kSentinel), nin(30, 1.0f), nout(30, kSentinel);
    const VQM t;
    const VQM singular(Vec3<float>(0), quatWXYZ(1.0f, 0.0f, 0.0f, 0.0f),
                       diagonal(Vec3<float>(1, 0, 1)));
    struct Bad {
        const char* what;
        vqm::TransformPointsJob<float> job;
        Errc code;
        vqm::gpu::TransformPointsOptions options{};
    };
    const std::vector<Bad> cases = {
        {"output shorter than input",
         {t, {in.data(), 10, 3}, {out.data(), 9, 3}, {}, {}},
         Errc::size_mismatch},
        {"input without data",
         {t, {nullptr, 10, 3}, {out.data(), 10, 3}, {}, {}},
         Errc::invalid_argument},
        {"output without data",
         {t, {in.data(), 10, 3}, {nullptr, 10, 3}, {}, {}},
         Errc::invalid_argument},
        {"stride 2", {t, {in.data(), 10, 2}, {out.data(), 10, 3}, {}, {}}, Errc::invalid_argument},
        {"overlapping arrays",
         {t, {out.data(), 9, 3}, {out.data() + 1, 9, 3}, {}, {}},
         Errc::invalid_argument},
        {"normals without output",
         {t, {in.data(), 10, 3}, {out.data(), 10, 3}, {nin.data(), 10, 3}, {}},
         Errc::size_mismatch},
        {"fewer normals than points",
         {t, {in.data(), 10, 3}, {out.data(), 10, 3}, {nin.data(), 9, 3}, {nout.data(), 9, 3}},
         Errc::size_mismatch},
        {"point and normal outputs overlap",
         {t, {in.data(), 5, 3}, {out.data(), 5, 3}, {nin.data(), 5, 3}, {out.data() + 3, 5, 3}},
         Errc::invalid_argument},
        {"normals of a singular M",
         {singular,
          {in.data(), 10, 3},
          {out.data(), 10, 3},
          {nin.data(), 10, 3},
          {nout.data(), 10, 3}},
         Errc::singular_matrix},
        {"unknown form",
         {t, {in.data(), 10, 3}, {out.data(), 10, 3}, {}, {}},
         Errc::invalid_argument,
         {static_cast<TransformForm>(7)}},
    };
    for (const Bad& b : cases) {
        SCOPED_TRACE(b.what);
        const Status v = vqm::gpu::validate(b.job, b.options);
        ASSERT_FALSE(v);
        EXPECT_EQ(v.error().code, b.code) << v.error().message;
        if (b.options.form == TransformForm::quaternion ||
            b.options.form == TransformForm::affine) {
            const Status cpu = b.job.validate();
            ASSERT_FALSE(cpu);
            EXPECT_EQ(cpu.error().code, b.code);
        }
        const Status r = vqm::gpu::run(ctx, b.job, b.options);
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error().code, b.code);
        for (float x : out) ASSERT_EQ(x, kSentinel);
        for (float x : nout) ASSERT_EQ(x, kSentinel);
    }
    // The context still works after refusals.
    const vqm::TransformPointsJob<float> ok{t, {in.data(), 10, 3}, {out.data(), 10, 3}, {}, {}};
    EXPECT_TRUE(vqm::gpu::run(ctx, ok));
    EXPECT_EQ(std::vector<float>(out.begin(), out.begin() + 30), in);
}

// pointsPerInvocation takes 0 (the default), 1, 4, 8 or 16; anything else is refused before any
// work, with the outputs untouched, and the default is one of the allowed values.
TEST_F(gpu_transform, PointsPerInvocationIsValidated) {
    Context& ctx = open();
    const std::uint32_t d = vqm::gpu::defaultPointsPerInvocation(ctx.deviceInfo());
    EXPECT_TRUE(d == 1 || d == 4 || d == 8 || d == 16) << d;
    std::vector<float> in(30, 1.0f), out(30, kSentinel);
    for (std::uint32_t bad : {2u, 3u, 5u, 12u, 32u, 0xffffffffu}) {
        const vqm::TransformPointsJob<float> job{
            VQM(), {in.data(), 10, 3}, {out.data(), 10, 3}, {}, {}};
        const vqm::gpu::TransformPointsOptions o{TransformForm::affine, bad};
        const Status v = vqm::gpu::validate(job, o);
        ASSERT_FALSE(v) << bad;
        EXPECT_EQ(v.error().code, Errc::invalid_argument);
        const Status r = vqm::gpu::run(ctx, job, o);
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error().code, Errc::invalid_argument);
        for (float x : out) ASSERT_EQ(x, kSentinel);
    }
    for (std::uint32_t good : {0u, 1u, 4u, 8u, 16u}) {
        const vqm::TransformPointsJob<float> job{
            VQM(), {in.data(), 10, 3}, {out.data(), 10, 3}, {}, {}};
        EXPECT_TRUE(vqm::gpu::validate(job, {TransformForm::affine, good})) << good;
    }
}

// One context runs jobs of every variant and size in turn: buffers grow and are reused,
// pipelines are built once per variant.
TEST_F(gpu_transform, OneContextManyJobs) {
    Context& ctx = open();
    vqm::test::Random rng(12);
    FastRandom frng(13);
    for (std::size_t n :
         {std::size_t(5), std::size_t(300'000), std::size_t(7), std::size_t(70'001)}) {
        for (std::size_t stride : {3u, 4u}) {
            for (bool normals : {false, true}) {
                const VQM t = randomTransform(rng, true);
                const auto in = randomPoints(n, stride, frng);
                const auto nin = randomNormals(n, stride, frng);
                std::vector<float> g(n * stride, kSentinel), c = g, gn = g, cn = g;
                vqm::TransformPointsJob<float> cpu{
                    t, {in.data(), n, stride}, {c.data(), n, stride}, {}, {}};
                vqm::TransformPointsJob<float> job{
                    t, {in.data(), n, stride}, {g.data(), n, stride}, {}, {}};
                if (normals) {
                    cpu.normalsIn = job.normalsIn = {nin.data(), n, stride};
                    cpu.normalsOut = {cn.data(), n, stride};
                    job.normalsOut = {gn.data(), n, stride};
                }
                ASSERT_TRUE(cpu.run());
                const Status s = vqm::gpu::run(ctx, job);
                ASSERT_TRUE(s) << s.error().message;
                expectPointsClose(t, in, stride, g, c, stride, n);
                if (normals) expectNormalsClose(t, nin, stride, gn, cn, stride, n);
            }
        }
    }
}

}  // namespace
