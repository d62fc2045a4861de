// Tests for native.hpp: every native code path against the reference jobs (jobs.hpp), which are
// the oracle (docs/STYLE.md, "The oracle"), on seeded random inputs; tail sizes; unaligned,
// in-place, strided,
// vec4 and mixed layouts; cached and streaming stores; one and several threads; the hierarchy
// over many instances; and the same errors as the reference for every invalid input.
//
// Tolerance for points (float and double alike, eps = the type's machine epsilon): for every
// output coordinate,
//     |native - reference| <= 32 eps (|v|_inf + ||M||_F |r|_2).
// Why: s = |v|_inf + ||M||_F |r|_2 bounds every intermediate of both computations (R is a
// rotation, |M r| <= ||M||_F |r|). The reference rounds M r (about 3 eps s), then the
// quaternion sandwich v + 2 w (u x v) + 2 u x (u x v) with |u| <= 1 (about 10 eps s), then adds v;
// the stored q is unit only to about 2 eps, which both paths share (the native affine is
// mat3_cast of the same stored q). The native path rounds R M once to T (computed in double) and
// then does three multiply-adds (about 4 eps s). So they can differ by about 20 eps s; 32 leaves
// headroom, and the largest ratio seen is printed by each test. The bound is per point, not
// relative to each coordinate, because a coordinate near zero comes from cancellation of terms
// of size s. Both paths are also checked against an exact double oracle with 16 eps s.
//
// Normals: the reference builds R M^-T in T, whose error grows with the condition number of M,
// the native path in double. So |native - reference| <= 64 eps kappa_F(M) per coordinate of a
// unit vector, kappa_F(M) = ||M||_F ||M^-1||_F.
//
// Hierarchy: the native kernels do the reference's compose() operations in the same order, so
// without fused multiply-adds the results are bit-identical (checked when this file is built
// without FMA, as the portable path always is); with FMA the difference is a few eps per
// compose, growing with depth: |native - reference| <= 64 eps (depth + 1) max(1, |entry|max) on
// the 3x4 model matrices.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/jobs.hpp"
#include "vqm/native.hpp"
#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

using native::Path;
using native::Stores;

constexpr std::size_t kSizes[] = {0, 1, 7, 8, 9, 15, 16, 17, 1023, 100003};
constexpr double kPointTolerance = 32.0;   // in eps * (|v| + ||M|| |r|), see the file comment
constexpr double kOracleTolerance = 16.0;  // native against exact double, same unit
constexpr double kNormalTolerance = 64.0;  // in eps * kappa_F(M)

template <typename T>
constexpr double eps() {
    return static_cast<double>(std::numeric_limits<T>::epsilon());
}

// Over-allocated storage whose data() is 64-byte aligned plus `offset` elements, with a guard
// of 64 bytes on each side, so that alignment heads are exercised deterministically and writes
// outside the array are seen. Filled with a sentinel.
template <typename T>
class Buffer {
  public:
    static constexpr T kSentinel = T(12345.5);
    static constexpr std::size_t kGuard = 64 / sizeof(T);

    Buffer(std::size_t elements, std::size_t offset)
        : raw_(elements + offset + 3 * kGuard, kSentinel), size_(elements) {
        const auto addr = reinterpret_cast<std::uintptr_t>(raw_.data());
        start_ = ((64 - addr % 64) % 64) / sizeof(T) + kGuard + offset;
    }
    // Copies keep their offset from an aligned address only up to the allocator's alignment;
    // they are used as plain arrays.
    T* data() { return raw_.data() + start_; }
    const T* data() const { return raw_.data() + start_; }
    std::size_t size() const { return size_; }
    T& operator[](std::size_t i) { return data()[i]; }
    const T& operator[](std::size_t i) const { return data()[i]; }
    // The guard elements on both sides still hold the sentinel.
    bool guardsIntact() const {
        for (std::size_t k = 1; k <= kGuard; ++k)
            if (!(data()[-static_cast<std::ptrdiff_t>(k)] == kSentinel) ||
                !(data()[size_ + k - 1] == kSentinel))
                return false;
        return true;
    }

  private:
    std::vector<T> raw_;
    std::size_t size_ = 0;
    std::size_t start_ = 0;
};

template <typename T>
BasicVQM<T> randomTransform(Random& rng, bool generalM) {
    return rng.vqm(generalM).template cast<T>();
}

double frobenius(const Mat3<double>& m) {
    double s = 0;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) s += m[c][r] * m[c][r];
    return std::sqrt(s);
}

struct Config {
    Path path;
    unsigned threads;
    Stores stores;
};

void PrintTo(const Config& c, std::ostream* os) {
    *os << native::pathName(c.path) << ", " << c.threads << " threads, "
        << (c.stores == Stores::cached ? "cached" : "streaming") << " stores";
}

std::string configName(const testing::TestParamInfo<Config>& info) {
    const char* stores = info.param.stores == Stores::cached ? "cached" : "streaming";
    return std::string(native::pathName(info.param.path)) + "_" +
           std::to_string(info.param.threads) + "threads_" + stores;
}

// The pool the tests use for several threads: 3 threads, more than the cores of a small machine,
// so that pieces really are shared out even when the machine is busy.
native::ThreadPool& testPool() {
    static native::ThreadPool pool(3);
    return pool;
}

native::Options optionsFor(const Config& c) {
    native::Options o;
    o.path = c.path;
    o.maxThreads = c.threads;
    o.pool = &testPool();
    o.stores = c.stores;
    o.minItemsPerThread = 64;  // split even the small batches, to test the split
    return o;
}

// One layout case: strides in and out, starting offsets, in place or not.
struct Layout {
    const char* name;
    std::size_t inStride, outStride;
    std::size_t inOffset, outOffset;
    bool inPlace;
};

constexpr Layout kLayouts[] = {
    {"packed", 3, 3, 0, 0, false},
    {"packed, unaligned by one element", 3, 3, 1, 1, false},
    {"packed, input aligned, output unaligned", 3, 3, 0, 5, false},
    {"packed in place", 3, 3, 0, 0, true},
    {"packed in place, unaligned", 3, 3, 1, 1, true},
    {"vec4", 4, 4, 0, 0, false},
    {"vec4, unaligned", 4, 4, 1, 3, false},
    {"vec4 in place", 4, 4, 0, 0, true},
    {"record stride 7 to packed", 7, 3, 2, 0, false},
    {"packed to vec4", 3, 4, 0, 1, false},
    {"stride 5 in place", 5, 5, 0, 0, true},
};

template <typename T>
struct PointCase {
    Buffer<T> in, outNative, outReference;
    StridedPoints<const T> input;
    StridedPoints<T> nativeOut, referenceOut;

    PointCase(Random& rng, std::size_t n, const Layout& l, T lo, T hi)
        : in(n * l.inStride + 3, l.inOffset),
          outNative(n * std::max(l.inStride, l.outStride) + 3,
                    l.inPlace ? l.inOffset : l.outOffset),
          outReference(n * std::max(l.inStride, l.outStride) + 3,
                       l.inPlace ? l.inOffset : l.outOffset) {
        for (std::size_t i = 0; i < in.size(); ++i) in[i] = static_cast<T>(rng.uniform(lo, hi));
        if (l.inPlace) {
            for (std::size_t i = 0; i < in.size(); ++i) outNative[i] = outReference[i] = in[i];
            nativeOut = {outNative.data(), n, l.inStride};
            referenceOut = {outReference.data(), n, l.inStride};
            // In place: each job reads the array it writes.
            input = {nullptr, n, l.inStride};
        } else {
            input = {in.data(), n, l.inStride};
            nativeOut = {outNative.data(), n, l.outStride};
            referenceOut = {outReference.data(), n, l.outStride};
        }
    }
    StridedPoints<const T> nativeIn(const Layout& l) const {
        return l.inPlace ? StridedPoints<const T>{nativeOut.data, nativeOut.count, nativeOut.stride}
                         : input;
    }
    StridedPoints<const T> referenceIn(const Layout& l) const {
        return l.inPlace ? StridedPoints<const T>{referenceOut.data, referenceOut.count,
                                                  referenceOut.stride}
                         : input;
    }
};

// The largest error of native against reference and oracle, in the units of the file comment.
struct PointErrors {
    double reference = 0, oracle = 0;
};

template <typename T>
PointErrors comparePoints(const BasicVQM<T>& t, const Buffer<T>& original,
                          std::size_t originalStride, const StridedPoints<T>& nat,
                          const StridedPoints<T>& ref, const char* what) {
    PointErrors e;
    const glm::dmat4 oracle =
        oracleMatrix(Vec3<double>(t.v()), Quat<double>(t.q()), Mat3<double>(t.M()));
    const double normM = frobenius(Mat3<double>(t.M()));
    const Vec3<double> v(t.v());
    const double vmax = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    for (std::size_t i = 0; i < nat.count; ++i) {
        const T* p = original.data() + i * originalStride;
        const Vec3<double> r(p[0], p[1], p[2]);
        const double s = (vmax + normM * glm::length(r)) * eps<T>();
        const Vec3<double> exact = applyMatrix(oracle, r);
        for (int c = 0; c < 3; ++c) {
            const double a = nat.data[i * nat.stride + c];
            const double b = ref.data[i * ref.stride + c];
            e.reference = std::max(e.reference, std::abs(a - b) / s);
            e.oracle = std::max(e.oracle, std::abs(a - exact[c]) / s);
            if (!(std::abs(a - b) <= kPointTolerance * s)) {
                ADD_FAILURE() << what << ": point " << i << " coordinate " << c << ": native " << a
                              << ", reference " << b << ", allowed " << kPointTolerance * s;
                return e;
            }
        }
    }
    return e;
}

// Elements of `buf` that are not x, y, z of one of the `n` points at `stride` must still hold the
// sentinel (or, in place, the input): padding and the space around the array are never written.
template <typename T>
void expectPaddingUntouched(const Buffer<T>& buf, const Buffer<T>* original, std::size_t n,
                            std::size_t stride, const char* what) {
    for (std::size_t i = 0; i < buf.size(); ++i) {
        const bool written = i < n * stride && i % stride < 3;
        if (written) continue;
        const T want = original ? (*original)[i] : Buffer<T>::kSentinel;
        if (!(buf[i] == want)) {
            ADD_FAILURE() << what << ": element " << i << " outside the points was written";
            return;
        }
    }
    if (!buf.guardsIntact()) ADD_FAILURE() << what << ": an element around the array was written";
}

// A test over native paths: skipped where this machine cannot run the path.
template <typename Param>
class NativeTest : public testing::TestWithParam<Param> {
  protected:
    void SetUp() override {
        if (!native::pathSupported(this->GetParam().path))
            GTEST_SKIP() << native::pathName(this->GetParam().path)
                         << " is not supported on this machine";
    }
};

class NativePoints : public NativeTest<Config> {
  protected:
    template <typename T>
    void run(std::uint64_t seed) {
        Random rng(seed);
        PointErrors worst;
        for (const Layout& l : kLayouts) {
            for (std::size_t n : kSizes) {
                for (bool generalM : {false, true}) {
                    const std::string what = std::string(l.name) + ", n = " + std::to_string(n) +
                                             (generalM ? ", general M" : ", diagonal M");
                    SCOPED_TRACE(what);
                    const BasicVQM<T> t = randomTransform<T>(rng, generalM);
                    PointCase<T> pc(rng, n, l, T(-50), T(50));
                    Buffer<T> original = pc.outNative;  // in place: the input, to check padding
                    vqm::TransformPointsJob<T> ref{t, pc.referenceIn(l), pc.referenceOut, {}, {}};
                    ASSERT_TRUE(ref.run().ok());
                    const vqm::TransformPointsJob<T> job{t, pc.nativeIn(l), pc.nativeOut, {}, {}};
                    const Status s = native::run(job, optionsFor(GetParam()));
                    ASSERT_TRUE(s.ok()) << s.error().message;
                    const Buffer<T>& src = l.inPlace ? original : pc.in;
                    const PointErrors e = comparePoints(t, src, l.inStride, pc.nativeOut,
                                                        pc.referenceOut, what.c_str());
                    worst.reference = std::max(worst.reference, e.reference);
                    worst.oracle = std::max(worst.oracle, e.oracle);
                    EXPECT_LE(e.oracle, kOracleTolerance) << "native against the double oracle";
                    expectPaddingUntouched(pc.outNative, l.inPlace ? &original : nullptr, n,
                                           pc.nativeOut.stride, what.c_str());
                    if (HasFailure()) return;
                }
            }
        }
        std::cout << "largest error, in eps (|v| + ||M|| |r|): against the reference "
                  << worst.reference << ", against the double oracle " << worst.oracle << "\n";
    }
};

TEST_P(NativePoints, FloatMatchesReference) {
    run<float>(101);
}
TEST_P(NativePoints, DoubleMatchesReference) {
    run<double>(202);
}

// Normals (by the inverse transpose, renormalised) beside points, in one job.
template <typename T>
void checkNormals(const Config& cfg, std::uint64_t seed) {
    Random rng(seed);
    double worst = 0;
    for (std::size_t n : kSizes) {
        for (const Layout& l : {kLayouts[1], kLayouts[3], kLayouts[6], kLayouts[8]}) {
            SCOPED_TRACE(std::string(l.name) + ", n = " + std::to_string(n));
            const BasicVQM<T> t = randomTransform<T>(rng, true);
            PointCase<T> pts(rng, n, l, T(-50), T(50));
            PointCase<T> nrm(rng, n, l, T(-1), T(1));
            Buffer<T> original = nrm.outNative;
            vqm::TransformPointsJob<T> ref{t, pts.referenceIn(l), pts.referenceOut,
                                           nrm.referenceIn(l), nrm.referenceOut};
            ASSERT_TRUE(ref.run().ok());
            const vqm::TransformPointsJob<T> job{t, pts.nativeIn(l), pts.nativeOut, nrm.nativeIn(l),
                                                 nrm.nativeOut};
            const Status s = native::run(job, optionsFor(cfg));
            ASSERT_TRUE(s.ok()) << s.error().message;
            const Mat3<double> M(t.M());
            const double kappa = frobenius(M) * frobenius(glm::inverse(M));
            for (std::size_t i = 0; i < n; ++i) {
                for (int c = 0; c < 3; ++c) {
                    const double a = nrm.nativeOut.data[i * nrm.nativeOut.stride + c];
                    const double b = nrm.referenceOut.data[i * nrm.referenceOut.stride + c];
                    const double err = std::abs(a - b) / (eps<T>() * kappa);
                    worst = std::max(worst, err);
                    ASSERT_LE(err, kNormalTolerance)
                        << "normal " << i << " coordinate " << c << ": " << a << " vs " << b;
                }
            }
            expectPaddingUntouched(nrm.outNative, l.inPlace ? &original : nullptr, n,
                                   nrm.nativeOut.stride, l.name);
        }
    }
    std::cout << "largest normal error, in eps kappa(M): " << worst << "\n";
}

TEST_P(NativePoints, FloatNormalsMatchReference) {
    checkNormals<float>(GetParam(), 303);
}
TEST_P(NativePoints, DoubleNormalsMatchReference) {
    checkNormals<double>(GetParam(), 404);
}

// NaN in, NaN out, as the reference: a NaN coordinate spreads to all three outputs of its point.
TEST_P(NativePoints, NaNPassesThrough) {
    Random rng(505);
    const VQM t = randomTransform<float>(rng, true);
    std::vector<float> in(3 * 40, 1.0f), out(in.size()), refOut(in.size());
    for (std::size_t i = 0; i < 40; i += 3)
        in[3 * i + i % 3] = std::numeric_limits<float>::quiet_NaN();
    vqm::TransformPointsJob<float> ref{
        t, packed(std::span<const float>(in)), packed(std::span<float>(refOut)), {}, {}};
    ASSERT_TRUE(ref.run().ok());
    auto job = ref;
    job.output = packed(std::span<float>(out));
    ASSERT_TRUE(native::run(job, optionsFor(GetParam())).ok());
    for (std::size_t k = 0; k < in.size(); ++k)
        EXPECT_EQ(std::isnan(out[k]), std::isnan(refOut[k])) << "element " << k;
}

std::vector<Config> allConfigs() {
    std::vector<Config> out;
    for (Path p : {Path::portable, Path::avx2, Path::avx512, Path::automatic})
        for (unsigned threads : {1u, 2u, 3u})
            for (Stores s : {Stores::cached, Stores::streaming}) out.push_back({p, threads, s});
    return out;
}

INSTANTIATE_TEST_SUITE_P(AllPaths, NativePoints, testing::ValuesIn(allConfigs()), configName);

// Stores::automatic streams only above the threshold and never in place; the results are the same.
TEST(NativePointsStores, AutomaticAboveThresholdMatchesCached) {
    const std::size_t n = native::kStreamingThresholdBytes / (3 * sizeof(float)) + 1001;
    Random rng(606);
    const VQM t = randomTransform<float>(rng, true);
    std::vector<float> in(3 * n);
    for (float& x : in) x = static_cast<float>(rng.uniform(-50, 50));
    std::vector<float> a(in.size()), b(in.size());
    vqm::TransformPointsJob<float> job{
        t, packed(std::span<const float>(in)), packed(std::span<float>(a)), {}, {}};
    ASSERT_TRUE(native::run(job).ok());
    job.output = packed(std::span<float>(b));
    native::Options cached;
    cached.stores = Stores::cached;
    ASSERT_TRUE(native::run(job, cached).ok());
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
}

// ---------------------------------------------------------------------------------------------
// Validation: the same Status as the reference for every invalid input, outputs untouched.

// For a point or a hierarchy job.
template <typename Job>
void expectSameError(const Job& ref, const char* what) {
    SCOPED_TRACE(what);
    const Status want = ref.validate();
    ASSERT_FALSE(want.ok()) << "the reference accepts this case";
    for (Path p : native::supportedPaths()) {
        native::Options o;
        o.path = p;
        const Status v = native::validate(ref, o);
        const Status r = native::run(ref, o);
        ASSERT_FALSE(v.ok());
        ASSERT_FALSE(r.ok());
        EXPECT_EQ(v.error().code, want.error().code);
        EXPECT_EQ(v.error().message, want.error().message);
        EXPECT_EQ(r.error().code, want.error().code);
        EXPECT_EQ(r.error().message, want.error().message);
    }
}

template <typename T>
void invalidPointJobs() {
    std::vector<T> a(3 * 10, T(1)), b(3 * 10, T(7)), c(3 * 10, T(2)), d(3 * 10, T(9));
    const auto A = [&](std::size_t n, std::size_t stride = 3) {
        return StridedPoints<const T>{a.data(), n, stride};
    };
    const auto B = [&](std::size_t n, std::size_t stride = 3) {
        return StridedPoints<T>{b.data(), n, stride};
    };
    const BasicVQM<T> t;
    using Job = vqm::TransformPointsJob<T>;
    expectSameError(Job{t, {nullptr, 3, 3}, B(3), {}, {}}, "input without data");
    expectSameError(Job{t, A(3), {nullptr, 3, 3}, {}, {}}, "output without data");
    expectSameError(Job{t, A(3, 2), B(3), {}, {}}, "input stride 2");
    expectSameError(Job{t, A(3), B(3, 1), {}, {}}, "output stride 1");
    expectSameError(Job{t, A(3), B(4), {}, {}}, "output larger than input");
    expectSameError(Job{t, A(4), B(3), {}, {}}, "output smaller than input");
    expectSameError(Job{t, {b.data(), 4, 3}, {b.data() + 1, 4, 3}, {}, {}},
                    "overlap shifted by one element");
    expectSameError(Job{t, {b.data(), 3, 4}, {b.data(), 3, 3}, {}, {}},
                    "same data, different strides");
    expectSameError(Job{t, A(3), B(3), {c.data(), 3, 3}, {}}, "normal output missing");
    expectSameError(Job{t, A(3), B(3), {c.data(), 2, 3}, {d.data(), 2, 3}},
                    "fewer normals than points");
    expectSameError(Job{t, A(3), B(3), {nullptr, 3, 3}, {d.data(), 3, 3}},
                    "normal input without data");
    expectSameError(Job{t, A(3), B(3), {c.data(), 3, 3}, {d.data(), 3, 2}}, "normal stride 2");
    expectSameError(Job{t, A(3), B(3), {d.data(), 3, 3}, {d.data() + 2, 3, 3}}, "normal overlap");
    expectSameError(Job{t, A(3), B(3), {c.data(), 3, 3}, {b.data() + 3, 3, 3}},
                    "normals overwrite points");
    const BasicVQM<T> singular =
        BasicVQM<T>::make(Vec3<T>(0), quatWXYZ<T>(1, 0, 0, 0), Mat3<T>(T(0))).value();
    expectSameError(Job{singular, A(3), B(3), {c.data(), 3, 3}, {d.data(), 3, 3}},
                    "singular M with normals");
    // Nothing was written by any failed run.
    for (T x : b) EXPECT_EQ(x, T(7));
    for (T x : d) EXPECT_EQ(x, T(9));
}

TEST(NativeValidation, FloatPointJobsGiveTheReferenceErrors) {
    invalidPointJobs<float>();
}
TEST(NativeValidation, DoublePointJobsGiveTheReferenceErrors) {
    invalidPointJobs<double>();
}

TEST(NativeValidation, ValidEdgeCasesAreAccepted) {
    std::vector<float> a(30, 1.0f);
    using Job = vqm::TransformPointsJob<float>;
    EXPECT_TRUE(native::run(Job{VQM(), {}, {}, {}, {}}).ok()) << "empty";
    EXPECT_TRUE(native::run(Job{VQM(), {nullptr, 0, 3}, {nullptr, 0, 1}, {}, {}}).ok())
        << "no points, no checks";
    EXPECT_TRUE(native::run(Job{VQM(), {a.data(), 10, 3}, {a.data(), 10, 3}, {}, {}}).ok())
        << "in place";
    // A singular M is fine without normals.
    const VQM zero =
        VQM::make(Vec3<float>(1), quatWXYZ(1.0f, 0.0f, 0.0f, 0.0f), Mat3<float>(0.0f)).value();
    std::vector<float> out(30, 5.0f);
    EXPECT_TRUE(native::run(Job{zero, {a.data(), 10, 3}, {out.data(), 10, 3}, {}, {}}).ok());
    for (float x : out) EXPECT_EQ(x, 1.0f);
}

TEST(NativeValidation, UnknownPathIsUnsupported) {
    std::vector<float> a(30, 1.0f), b(30, 7.0f);
    native::Options o;
    o.path = static_cast<Path>(99);
    vqm::TransformPointsJob<float> job{VQM(), {a.data(), 10, 3}, {b.data(), 10, 3}, {}, {}};
    const Status s = native::run(job, o);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, Errc::unsupported);
    EXPECT_NE(s.error().message.find("unknown"), std::string::npos) << s.error().message;
    for (float x : b) EXPECT_EQ(x, 7.0f);
    // Reference errors come first.
    job.output.count = 9;
    EXPECT_EQ(native::run(job, o).error().code, Errc::size_mismatch);
}

TEST(NativePaths, NamesAndSupport) {
    EXPECT_STREQ(native::pathName(Path::automatic), "automatic");
    EXPECT_STREQ(native::pathName(Path::portable), "portable");
    EXPECT_STREQ(native::pathName(Path::avx2), "avx2");
    EXPECT_STREQ(native::pathName(Path::avx512), "avx512");
    EXPECT_TRUE(native::pathSupported(Path::automatic));
    EXPECT_TRUE(native::pathSupported(Path::portable));
    const auto paths = native::supportedPaths();
    ASSERT_FALSE(paths.empty());
    EXPECT_EQ(paths.front(), Path::portable);
    EXPECT_EQ(paths.back(), native::bestPath());
    if (native::pathSupported(Path::avx512)) {
        EXPECT_TRUE(native::pathSupported(Path::avx2)) << "AVX-512 here implies AVX2";
    }
    std::cout << "best path on this machine: " << native::pathName(native::bestPath()) << "\n";
}

// ---------------------------------------------------------------------------------------------
// Hierarchies.

// A chain 0 <- 1 <- 2 ..., so that every child follows its parent in the order (the lanes reuse
// path).
std::vector<std::int32_t> chain(int n) {
    std::vector<std::int32_t> parents(n);
    for (int k = 0; k < n; ++k) parents[k] = k - 1;
    return parents;
}

template <typename T>
BasicVQM<T> randomLocal(Random& rng) {
    // Scale near 1 with some shear, so that 60-deep chains neither blow up nor vanish.
    Mat3<double> M = rng.diagonalScale(0.7, 1.4);
    if (rng.uniform(0, 1) < 0.5)
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r)
                if (c != r) M[c][r] = rng.uniform(-0.3, 0.3);
    return VQMd(rng.vec(-2, 2), rng.unitQuat(), M).template cast<T>();
}

struct HierarchyConfig {
    Path path;
    unsigned threads;
};

void PrintTo(const HierarchyConfig& c, std::ostream* os) {
    *os << native::pathName(c.path) << ", " << c.threads << " threads";
}

class NativeHierarchy : public NativeTest<HierarchyConfig> {
  protected:
    template <typename T>
    void check(const std::vector<std::int32_t>& parents, std::size_t instances, std::uint64_t seed,
               bool passLevels) {
        Random rng(seed);
        const std::size_t joints = parents.size();
        std::vector<BasicVQM<T>> locals(instances * joints);
        for (auto& l : locals) l = randomLocal<T>(rng);
        std::vector<BasicVQM<T>> nat(locals.size()), ref(locals.size());
        const HierarchyLevels levels = analyzeHierarchy(parents).value();
        vqm::LocalToModelJob<T> refJob{parents, passLevels ? &levels : nullptr, instances, locals,
                                       ref};
        ASSERT_TRUE(refJob.run().ok());
        native::Options o;
        o.path = GetParam().path;
        o.maxThreads = GetParam().threads;
        o.pool = &testPool();
        o.minItemsPerThread = 64;
        auto job = refJob;
        job.models = nat;
        const Status s = native::run(job, o);
        ASSERT_TRUE(s.ok()) << s.error().message;

        // Bit-identical without FMA; see the file comment.
#if defined(__FMA__)
        const bool exact = false;
#else
        const bool exact = GetParam().path == Path::portable;
#endif
        double worst = 0;
        for (std::size_t i = 0; i < instances; ++i) {
            for (std::size_t j = 0; j < joints; ++j) {
                const BasicVQM<T>& a = nat[i * joints + j];
                const BasicVQM<T>& b = ref[i * joints + j];
                if (exact) {
                    ASSERT_TRUE(a.v() == b.v() && a.q() == b.q() && a.M() == b.M())
                        << "instance " << i << " joint " << j << " differs from the reference";
                    continue;
                }
                const Mat4<T> ma = toMatrix(a), mb = toMatrix(b);
                double scale = 1, err = 0;
                for (int c = 0; c < 4; ++c)
                    for (int r = 0; r < 3; ++r) {
                        scale = std::max(scale, std::abs(double(mb[c][r])));
                        err = std::max(err, std::abs(double(ma[c][r]) - double(mb[c][r])));
                    }
                const double units = err / (eps<T>() * scale * (levels.depth[j] + 1));
                worst = std::max(worst, units);
                ASSERT_LE(units, 64.0)
                    << "instance " << i << " joint " << j << " depth " << levels.depth[j];
                ASSERT_NEAR(glm::length(a.q()), T(1), T(8) * std::numeric_limits<T>::epsilon());
            }
        }
        if (!exact) std::cout << "largest hierarchy error, in eps (depth + 1): " << worst << "\n";
    }
};

TEST_P(NativeHierarchy, ManyInstancesOfARandomForest) {
    Random rng(707);
    const auto parents = randomForest(rng, 64, 0.05);  // the shared generator (vqm_test_support)
    for (std::size_t instances : {0, 1, 3, 15, 16, 17, 33, 1000}) {
        SCOPED_TRACE("instances " + std::to_string(instances));
        check<float>(parents, instances, 800 + instances, instances % 2 == 0);
        check<double>(parents, instances, 900 + instances, instances % 2 == 1);
        if (HasFailure()) return;
    }
}

TEST_P(NativeHierarchy, DeepChainReusesLanes) {
    const auto parents = chain(60);
    check<float>(parents, 37, 1001, false);
    check<double>(parents, 37, 1002, true);
}

TEST_P(NativeHierarchy, SingleJointAndAllRoots) {
    check<float>({-1}, 20, 1101, false);
    check<float>(std::vector<std::int32_t>(9, -1), 20, 1102, false);
    check<double>({-1, 0}, 5, 1103, false);
}

std::vector<HierarchyConfig> hierarchyConfigs() {
    std::vector<HierarchyConfig> out;
    for (Path p : {Path::portable, Path::avx2, Path::avx512, Path::automatic})
        for (unsigned threads : {1u, 2u, 3u}) out.push_back({p, threads});
    return out;
}

std::string hierarchyConfigName(const testing::TestParamInfo<HierarchyConfig>& info) {
    return std::string(native::pathName(info.param.path)) + "_" +
           std::to_string(info.param.threads) + "threads";
}

INSTANTIATE_TEST_SUITE_P(AllPaths, NativeHierarchy, testing::ValuesIn(hierarchyConfigs()),
                         hierarchyConfigName);

template <typename T>
void invalidHierarchyJobs() {
    const std::vector<std::int32_t> parents{-1, 0, 1, 1};
    const std::vector<std::int32_t> cycle{1, 2, 0, -1};
    const std::vector<std::int32_t> outOfRange{-1, 0, 7, 1};
    const std::vector<std::int32_t> self{-1, 1, 0, 0};
    const HierarchyLevels three = analyzeHierarchy(std::vector<std::int32_t>{-1, 0, 0}).value();
    std::vector<BasicVQM<T>> locals(8), models(8);
    std::span<const BasicVQM<T>> L(locals);
    std::span<BasicVQM<T>> Mo(models);
    using Job = vqm::LocalToModelJob<T>;
    expectSameError(Job{parents, &three, 2, L, Mo}, "levels for another hierarchy");
    expectSameError(Job{parents, nullptr, 3, L, Mo}, "too many instances");
    expectSameError(Job{parents, nullptr, 1, L, Mo}, "too few instances for the locals");
    expectSameError(Job{parents, nullptr, 2, L, Mo.first(7)}, "models too short");
    expectSameError(Job{parents, nullptr, 2, L, std::span<BasicVQM<T>>(locals)},
                    "models are the locals");
    expectSameError(Job{cycle, nullptr, 2, L, Mo}, "cycle");
    expectSameError(Job{outOfRange, nullptr, 2, L, Mo}, "parent out of range");
    expectSameError(Job{self, nullptr, 2, L, Mo}, "own parent");
    expectSameError(Job{cycle, nullptr, 3, L, Mo}, "bad sizes are reported before the cycle");
    expectSameError(Job{parents, nullptr, std::numeric_limits<std::size_t>::max(), L, Mo},
                    "instance count that overflows");
    for (const auto& m : models)
        EXPECT_TRUE(m.v() == Vec3<T>(0) && m.q() == quatWXYZ<T>(1, 0, 0, 0));
}

TEST(NativeValidation, FloatHierarchyJobsGiveTheReferenceErrors) {
    invalidHierarchyJobs<float>();
}
TEST(NativeValidation, DoubleHierarchyJobsGiveTheReferenceErrors) {
    invalidHierarchyJobs<double>();
}

TEST(NativeValidation, EmptyHierarchies) {
    std::vector<VQM> none;
    EXPECT_TRUE(native::run(vqm::LocalToModelJob<float>{{}, nullptr, 1, none, none}).ok());
    EXPECT_TRUE(native::run(vqm::LocalToModelJob<float>{{}, nullptr, 1000, none, none}).ok());
    const std::vector<std::int32_t> p{-1, 0};
    EXPECT_TRUE(native::run(vqm::LocalToModelJob<float>{p, nullptr, 0, none, none}).ok());
}

// ---------------------------------------------------------------------------------------------
// The pool.

struct Coverage {
    std::vector<std::atomic<int>> hits;
    std::mutex m;
    std::set<std::thread::id> threads;
    explicit Coverage(std::size_t n) : hits(n) {}
    static void task(void* ctx, std::size_t b, std::size_t e) noexcept {
        auto& c = *static_cast<Coverage*>(ctx);
        for (std::size_t i = b; i < e; ++i) c.hits[i].fetch_add(1, std::memory_order_relaxed);
        std::lock_guard<std::mutex> lk(c.m);
        c.threads.insert(std::this_thread::get_id());
    }
};

TEST(NativePool, EveryIndexExactlyOnce) {
    native::ThreadPool pool(3);
    EXPECT_EQ(pool.threadCount(), 3u);
    for (std::size_t n : {0, 1, 2, 63, 64, 65, 1000, 100003}) {
        for (std::size_t grain : {1, 7, 64, 100000}) {
            for (unsigned threads : {0u, 1u, 2u, 3u, 8u}) {
                Coverage c(n);
                pool.parallelFor(n, grain, threads, &Coverage::task, &c);
                for (std::size_t i = 0; i < n; ++i)
                    ASSERT_EQ(c.hits[i].load(), 1) << "n " << n << " index " << i;
                if (threads == 1) {
                    EXPECT_LE(c.threads.size(), 1u);
                }
                EXPECT_LE(c.threads.size(), threads == 0 ? 3u : std::min(threads, 3u));
            }
        }
    }
}

TEST(NativePool, SeveralThreadsTakePart) {
    native::ThreadPool pool(2);
    // Pieces that take a while, so the worker wakes up before the caller has done them all.
    struct Slow {
        std::mutex m;
        std::set<std::thread::id> threads;
        static void task(void* ctx, std::size_t, std::size_t) noexcept {
            auto& s = *static_cast<Slow*>(ctx);
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
            std::lock_guard<std::mutex> lk(s.m);
            s.threads.insert(std::this_thread::get_id());
        }
    } slow;
    pool.parallelFor(100, 1, 0, &Slow::task, &slow);
    EXPECT_EQ(slow.threads.size(), 2u);
}

TEST(NativePool, NestedCallsRunInline) {
    native::ThreadPool pool(2);
    struct Outer {
        native::ThreadPool* pool;
        std::atomic<std::size_t> inner{0};
        static void innerTask(void* ctx, std::size_t b, std::size_t e) noexcept {
            static_cast<Outer*>(ctx)->inner.fetch_add(e - b);
        }
        static void task(void* ctx, std::size_t b, std::size_t e) noexcept {
            auto& o = *static_cast<Outer*>(ctx);
            for (std::size_t i = b; i < e; ++i) o.pool->parallelFor(10, 1, 0, &innerTask, &o);
        }
    } outer{&pool};
    pool.parallelFor(50, 1, 0, &Outer::task, &outer);
    EXPECT_EQ(outer.inner.load(), 500u);
}

TEST(NativePool, ConcurrentCallersShareOnePool) {
    native::ThreadPool pool(2);
    auto body = [&pool](std::uint64_t seed) {
        Random rng(seed);
        const VQM t = randomTransform<float>(rng, true);
        std::vector<float> in(3 * 50000), a(in.size()), b(in.size());
        for (float& x : in) x = static_cast<float>(rng.uniform(-10, 10));
        for (int k = 0; k < 20; ++k) {
            native::Options o;
            o.pool = &pool;
            o.minItemsPerThread = 1000;
            vqm::TransformPointsJob<float> job{
                t, packed(std::span<const float>(in)), packed(std::span<float>(a)), {}, {}};
            if (!native::run(job, o).ok()) return false;
            o.maxThreads = 1;
            job.output = packed(std::span<float>(b));
            if (!native::run(job, o).ok()) return false;
            if (std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) != 0) return false;
        }
        return true;
    };
    bool r1 = false, r2 = false;
    std::thread t1([&] { r1 = body(1); });
    std::thread t2([&] { r2 = body(2); });
    t1.join();
    t2.join();
    EXPECT_TRUE(r1);
    EXPECT_TRUE(r2);
}

TEST(NativePool, DefaultPoolUsesEveryCore) {
    EXPECT_EQ(native::defaultPool().threadCount(),
              std::max(1u, std::thread::hardware_concurrency()));
    EXPECT_EQ(native::ThreadPool(1).threadCount(), 1u);
}

}  // namespace
}  // namespace vqm::test
