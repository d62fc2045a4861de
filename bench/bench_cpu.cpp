// CPU benchmarks: the native path (vqm/native.hpp) beside its roofline and its peers.
//
//   Roofline   memcpy, a STREAM-style copy loop (ordinary stores) and copies with 16- and
//              64-byte non-temporal stores, on 1 and 2 threads.
//   Jobs       the reference vqm::TransformPointsJob (one thread, by design) and the native job
//              on every path this CPU runs, 1 and N threads, cached and streaming stores.
//   Peers      a hand-written GLM loop (mat3 * vec3 + v, and mat4 * vec4), Eigen's
//              Affine3f * Matrix3Xf, and PCL's transformPointCloud where PCL is found
//              (bench_pcl.cpp).
//   Hierarchy  10,000 instances of one 64-joint random tree: reference, native, and a loop over
//              4x4 matrices.
//
// Every row reports items/s (points or joints) and bytes/s counting bytes read plus bytes
// written, so a row divided by the memcpy row of the same size is its fraction of the roofline
// (bench/report.py prints that table from --benchmark_out JSON). Memory is allocated, filled
// and faulted in outside the timed loop; buffers are shared between rows of one size.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "bench_tree.hpp"
#include "vqm/jobs.hpp"
#include "vqm/native.hpp"
#include "vqm/vqm.hpp"

#if VQM_BENCH_HAVE_EIGEN
#include <Eigen/Geometry>
#endif
#if VQM_BENCH_HAVE_PCL
#include "bench_pcl.hpp"
#endif
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace {

using vqm::native::Path;
using vqm::native::Stores;

constexpr std::int64_t kM = 1 << 20;

// 64-byte aligned, untouched until fill().
template <typename T>
struct AlignedArray {
    struct Free {
        void operator()(T* p) const { std::free(p); }
    };
    std::unique_ptr<T, Free> data;
    std::size_t size = 0;

    explicit AlignedArray(std::size_t n) : size(n) {
        const std::size_t bytes = (n * sizeof(T) + 63) / 64 * 64;
        data.reset(static_cast<T*>(std::aligned_alloc(64, std::max<std::size_t>(bytes, 64))));
        if (!data) throw std::bad_alloc();
    }
    T* get() const { return data.get(); }
};

// One input and one output array per element type and layout, grown to the largest size asked
// for and reused by every row (so a 64M-point run allocates 2 x 768 MB once, not per row).
template <typename T>
struct Arrays {
    std::unique_ptr<AlignedArray<T>> in, out;
    std::size_t filled = 0;
};

template <typename T>
Arrays<T>& arrays(std::size_t elements) {
    static std::map<int, Arrays<T>> cache;  // one entry: key 0
    Arrays<T>& a = cache[0];
    if (!a.in || a.in->size < elements) {
        a.in.reset();
        a.out.reset();
        a.in = std::make_unique<AlignedArray<T>>(elements);
        a.out = std::make_unique<AlignedArray<T>>(elements);
        a.filled = 0;
    }
    if (a.filled < elements) {
        std::mt19937 gen(12345);
        std::uniform_real_distribution<float> d(-50.0f, 50.0f);
        // Random values in the first 64 Ki elements, repeated: every page is written (faulted in).
        const std::size_t period = std::min<std::size_t>(elements, 1 << 16);
        for (std::size_t i = 0; i < period; ++i) a.in->get()[i] = static_cast<T>(d(gen));
        for (std::size_t i = period; i < elements; ++i) a.in->get()[i] = a.in->get()[i % period];
        std::memset(a.out->get(), 0, elements * sizeof(T));
        a.filled = elements;
    }
    return a;
}

vqm::native::ThreadPool& pool() {
    static vqm::native::ThreadPool p(0);
    return p;
}

template <typename T>
vqm::BasicVQM<T> benchTransform() {
    const auto q = vqm::quatAxisAngle(vqm::Vec3<double>(1, 2, 3), 0.7).value();
    vqm::Mat3<double> M = vqm::diagonal(vqm::Vec3<double>(1.5, 0.5, 2.0));
    M[1][0] = 0.25;  // a shear, so M is general
    return vqm::VQMd(vqm::Vec3<double>(1, -2, 3), q, M).cast<T>();
}

void setCounters(benchmark::State& state, std::int64_t items, std::int64_t bytesPerItem) {
    state.SetItemsProcessed(state.iterations() * items);
    state.SetBytesProcessed(state.iterations() * items * bytesPerItem);
}

// Runs body(begin, end) over [0, n) split into `threads` equal contiguous parts on the shared
// pool (the same dispatch the native job uses), or inline for one thread.
template <typename F>
void split(std::size_t n, unsigned threads, F&& body) {
    if (threads <= 1) {
        body(std::size_t(0), n);
        return;
    }
    struct Ctx {
        std::remove_reference_t<F>* f;
        static void run(void* c, std::size_t b, std::size_t e) noexcept {
            (*static_cast<Ctx*>(c)->f)(b, e);
        }
    } ctx{&body};
    const std::size_t grain = (n + threads - 1) / threads;
    pool().parallelFor(n, (grain + 63) / 64 * 64, threads, &Ctx::run, &ctx);
}

// Times body(begin, end) over [0, elements) split over the threads of arg 1; the counters count
// the points of arg 0 at bytesPerPoint each.
template <typename F>
void timeSplit(benchmark::State& state, std::size_t elements, std::int64_t bytesPerPoint,
               F&& body) {
    const auto threads = static_cast<unsigned>(state.range(1));
    for (auto _ : state) {
        split(elements, threads, body);
        benchmark::ClobberMemory();
    }
    setCounters(state, state.range(0), bytesPerPoint);
}

// ---------------------------------------------------------------------------------------------
// Roofline.

// Args: points, threads, bytes per coordinate (4: the bytes of float points, 8: of double).
void BM_Memcpy(benchmark::State& state) {
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    const std::size_t elements = 3 * n * static_cast<std::size_t>(state.range(2)) / sizeof(float);
    auto& a = arrays<float>(elements);
    timeSplit(state, elements, 6 * state.range(2), [&](std::size_t b, std::size_t e) {
        std::memcpy(a.out->get() + b, a.in->get() + b, (e - b) * sizeof(float));
    });
}

// STREAM's Copy kernel, c[i] = a[i], as the compiler vectorises it: ordinary stores, so each
// destination line is read before it is written (what a naive transform loop also pays).
void BM_StreamCopy(benchmark::State& state) {
    const std::size_t n = static_cast<std::size_t>(state.range(0)), elements = 3 * n;
    auto& a = arrays<float>(elements);
    timeSplit(state, elements, 24, [&](std::size_t b, std::size_t e) {
        const float* __restrict src = a.in->get();
        float* __restrict dst = a.out->get();
        for (std::size_t i = b; i < e; ++i) dst[i] = src[i];
    });
}

#if defined(__x86_64__)
// The copy the native path's streaming stores compete with: 16-byte loads and non-temporal
// stores (SSE2, baseline on x86-64), so no destination line is read. Both arrays are 64-byte
// aligned and every piece starts on a multiple of 64 floats.
void BM_CopyNT(benchmark::State& state) {
    const std::size_t n = static_cast<std::size_t>(state.range(0)), elements = 3 * n;
    auto& a = arrays<float>(elements);
    timeSplit(state, elements, 24, [&](std::size_t b, std::size_t e) {
        const float* src = a.in->get();
        float* dst = a.out->get();
        std::size_t i = b;
        for (; i + 16 <= e; i += 16) {
            const __m128 v0 = _mm_load_ps(src + i), v1 = _mm_load_ps(src + i + 4);
            const __m128 v2 = _mm_load_ps(src + i + 8), v3 = _mm_load_ps(src + i + 12);
            _mm_stream_ps(dst + i, v0);
            _mm_stream_ps(dst + i + 4, v1);
            _mm_stream_ps(dst + i + 8, v2);
            _mm_stream_ps(dst + i + 12, v3);
        }
        for (; i < e; ++i) dst[i] = src[i];
        _mm_sfence();
    });
}

// The same with 64-byte loads and non-temporal stores (AVX-512F), a full cache line per store:
// the widest copy this CPU can do, and what the native AVX-512 path's stores look like.
__attribute__((target("avx512f"))) void copyNT512(const float* src, float* dst, std::size_t b,
                                                  std::size_t e) {
    std::size_t i = b;
    for (; i + 32 <= e; i += 32) {
        const __m512 v0 = _mm512_load_ps(src + i), v1 = _mm512_load_ps(src + i + 16);
        _mm512_stream_ps(dst + i, v0);
        _mm512_stream_ps(dst + i + 16, v1);
    }
    for (; i < e; ++i) dst[i] = src[i];
    _mm_sfence();
}

void BM_CopyNT512(benchmark::State& state) {
    if (!__builtin_cpu_supports("avx512f")) {
        state.SkipWithError("no AVX-512 on this CPU");
        return;
    }
    const std::size_t n = static_cast<std::size_t>(state.range(0)), elements = 3 * n;
    auto& a = arrays<float>(elements);
    timeSplit(state, elements, 24,
              [&](std::size_t b, std::size_t e) { copyNT512(a.in->get(), a.out->get(), b, e); });
}
#endif

// ---------------------------------------------------------------------------------------------
// Jobs.

// Times `run(job)` on the transform of n points (arg 0), `stride` T apart in and out.
template <typename T, typename Run>
void timeTransformJob(benchmark::State& state, std::size_t stride, Run run) {
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    auto& a = arrays<T>(stride * n);
    const vqm::TransformPointsJob<T> job{
        benchTransform<T>(), {a.in->get(), n, stride}, {a.out->get(), n, stride}, {}, {}};
    for (auto _ : state) {
        if (!run(job).ok()) state.SkipWithError("job failed");
        benchmark::ClobberMemory();
    }
    setCounters(state, state.range(0), 2 * stride * sizeof(T));
}

template <typename T>
void timeNative(benchmark::State& state, std::size_t stride, const vqm::native::Options& o) {
    timeTransformJob<T>(state, stride, [&](const vqm::TransformPointsJob<T>& job) {
        return vqm::native::run(job, o);
    });
}

// The bench pool, with the path of arg 1 and the threads of arg 2; nullopt, the row skipped,
// where this CPU cannot run the path.
std::optional<vqm::native::Options> pathOptions(benchmark::State& state) {
    const auto path = static_cast<Path>(state.range(1));
    if (!vqm::native::pathSupported(path)) {
        state.SkipWithError("path not supported on this CPU");
        return std::nullopt;
    }
    vqm::native::Options o;
    o.pool = &pool();
    o.path = path;
    o.maxThreads = static_cast<unsigned>(state.range(2));
    return o;
}

template <typename T>
void BM_Reference(benchmark::State& state) {
    timeTransformJob<T>(state, 3, [](const vqm::TransformPointsJob<T>& job) { return job.run(); });
}

// Args: points, path, threads, stores.
template <typename T>
void BM_Native(benchmark::State& state) {
    auto o = pathOptions(state);
    if (!o) return;
    o->stores = static_cast<Stores>(state.range(3));
    timeNative<T>(state, 3, *o);
}

// vec4 in, vec4 out (16 bytes each way per float point). Args: points, path, threads.
void BM_NativeVec4(benchmark::State& state) {
    if (auto o = pathOptions(state)) timeNative<float>(state, 4, *o);
}

// A small batch on the best path, split over `threads` whatever its size (minItemsPerThread 1),
// to measure what waking the pool costs against running inline. Args: points, threads.
void BM_NativeSmall(benchmark::State& state) {
    vqm::native::Options o;
    o.pool = &pool();
    o.maxThreads = static_cast<unsigned>(state.range(1));
    o.minItemsPerThread = 1;
    timeNative<float>(state, 3, o);
}

// ---------------------------------------------------------------------------------------------
// Peers.

// The loop anyone would write first with GLM: the affine precomputed once as mat3 + vec3.
void BM_GlmMat3(benchmark::State& state) {
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    auto& a = arrays<float>(3 * n);
    const vqm::VQM t = benchTransform<float>();
    const glm::mat3 A = glm::mat3_cast(t.q()) * t.M();
    const glm::vec3 v = t.v();
    static_assert(sizeof(glm::vec3) == 12);
    const auto* in = reinterpret_cast<const glm::vec3*>(a.in->get());
    auto* out = reinterpret_cast<glm::vec3*>(a.out->get());
    timeSplit(state, n, 24, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) out[i] = A * in[i] + v;
    });
}

// The 4x4 version: out = (M4 * vec4(p, 1)).xyz.
void BM_GlmMat4(benchmark::State& state) {
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    auto& a = arrays<float>(3 * n);
    const glm::mat4 M4 = vqm::toMatrix(benchTransform<float>());
    const auto* in = reinterpret_cast<const glm::vec3*>(a.in->get());
    auto* out = reinterpret_cast<glm::vec3*>(a.out->get());
    timeSplit(state, n, 24, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) out[i] = glm::vec3(M4 * glm::vec4(in[i], 1.0f));
    });
}

#if VQM_BENCH_HAVE_EIGEN
// Eigen's own expression: a 3xN column-major matrix is exactly packed x,y,z.
void BM_EigenAffine(benchmark::State& state) {
    const std::size_t n = static_cast<std::size_t>(state.range(0));
    auto& a = arrays<float>(3 * n);
    const glm::mat4 M4 = vqm::toMatrix(benchTransform<float>());
    Eigen::Affine3f T = Eigen::Affine3f::Identity();
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 3; ++r) T.matrix()(r, c) = M4[c][r];
    timeSplit(state, n, 24, [&](std::size_t b, std::size_t e) {
        const auto cols = static_cast<Eigen::Index>(e - b);
        Eigen::Map<const Eigen::Matrix3Xf> in(a.in->get() + 3 * b, 3, cols);
        Eigen::Map<Eigen::Matrix3Xf> out(a.out->get() + 3 * b, 3, cols);
        out.noalias() = T * in;
    });
}
#endif

// ---------------------------------------------------------------------------------------------
// Hierarchy: 10,000 instances of one 64-joint random tree.

constexpr std::size_t kInstances = vqm::bench::kTreeInstances;
constexpr std::size_t kJoints = vqm::bench::kTreeJoints;

// The shared tree (bench_tree.hpp) and this file's outputs.
struct HierarchyData : vqm::bench::BenchTree {
    std::vector<vqm::VQM> models;
    std::vector<glm::mat4> localMatrices, modelMatrices;

    HierarchyData() {
        models.resize(locals.size());
        localMatrices.resize(locals.size());
        for (std::size_t i = 0; i < locals.size(); ++i) localMatrices[i] = vqm::toMatrix(locals[i]);
        modelMatrices.resize(locals.size());
    }
};

HierarchyData& hierarchy() {
    static HierarchyData h;
    return h;
}

void hierarchyCounters(benchmark::State& state, std::size_t bytesPerJoint) {
    state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kInstances * kJoints));
    state.SetBytesProcessed(state.iterations() *
                            static_cast<std::int64_t>(kInstances * kJoints * bytesPerJoint));
}

void BM_HierarchyReference(benchmark::State& state) {
    auto& h = hierarchy();
    const vqm::LocalToModelJob<float> job{h.parents, &h.levels, kInstances, h.locals, h.models};
    for (auto _ : state) {
        if (!job.run().ok()) state.SkipWithError("job failed");
        benchmark::ClobberMemory();
    }
    hierarchyCounters(state, 2 * sizeof(vqm::VQM));
}

// Args: path, threads.
void BM_HierarchyNative(benchmark::State& state) {
    const auto path = static_cast<Path>(state.range(0));
    if (!vqm::native::pathSupported(path)) {
        state.SkipWithError("path not supported on this CPU");
        return;
    }
    auto& h = hierarchy();
    vqm::native::Options o;
    o.pool = &pool();
    o.path = path;
    o.maxThreads = static_cast<unsigned>(state.range(1));
    const vqm::LocalToModelJob<float> job{h.parents, &h.levels, kInstances, h.locals, h.models};
    for (auto _ : state) {
        if (!vqm::native::run(job, o).ok()) state.SkipWithError("job failed");
        benchmark::ClobberMemory();
    }
    hierarchyCounters(state, 2 * sizeof(vqm::VQM));
}

// What a matrix-based engine does: model = model[parent] * local, 4x4 floats, in level order.
void BM_HierarchyMat4(benchmark::State& state) {
    const auto threads = static_cast<unsigned>(state.range(0));
    auto& h = hierarchy();
    for (auto _ : state) {
        split(kInstances, threads, [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) {
                const glm::mat4* local = h.localMatrices.data() + i * kJoints;
                glm::mat4* model = h.modelMatrices.data() + i * kJoints;
                for (std::uint32_t j : h.levels.order) {
                    const std::int32_t p = h.parents[j];
                    model[j] = p < 0 ? local[j] : model[p] * local[j];
                }
            }
        });
        benchmark::ClobberMemory();
    }
    hierarchyCounters(state, 2 * sizeof(glm::mat4));
}

// ---------------------------------------------------------------------------------------------
// Registration.

const std::int64_t kSizes[] = {kM, 16 * kM, 64 * kM};
const Path kPaths[] = {Path::portable, Path::avx2, Path::avx512};

std::int64_t threadsN() {
    return static_cast<std::int64_t>(pool().threadCount());
}

std::vector<std::int64_t> threadCounts() {
    std::vector<std::int64_t> t{1};
    if (threadsN() > 1) t.push_back(threadsN());
    return t;
}

// Every row is timed by the wall clock: the work runs on pool threads, whose CPU time the
// default (the main thread's CPU time) would not see.
benchmark::internal::Benchmark* reg(const std::string& name, void (*fn)(benchmark::State&)) {
    return benchmark::RegisterBenchmark(name.c_str(), fn)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
}

// Calls row(path, threads) for every path this CPU runs and every thread count.
template <typename Row>
void forPathsAndThreads(Row row) {
    for (Path p : kPaths) {
        if (!vqm::native::pathSupported(p)) continue;
        for (std::int64_t t : threadCounts()) row(p, t);
    }
}

void registerAll() {
    for (std::int64_t n : kSizes) {
        const std::string size = std::to_string(n / kM) + "M";
        for (std::int64_t t : threadCounts()) {
            const std::string th = "/threads:" + std::to_string(t);
            reg("memcpy/" + size + th, BM_Memcpy)->Args({n, t, 4});
            reg("stream_copy/" + size + th, BM_StreamCopy)->Args({n, t});
#if defined(__x86_64__)
            reg("copy_nt/" + size + th, BM_CopyNT)->Args({n, t});
            reg("copy_nt512/" + size + th, BM_CopyNT512)->Args({n, t});
#endif
        }
        reg("reference/float/" + size, BM_Reference<float>)->Args({n});
        forPathsAndThreads([&](Path p, std::int64_t t) {
            const std::string name = std::string("native/") + vqm::native::pathName(p) + "/float/" +
                                     size + "/threads:" + std::to_string(t);
            reg(name + "/stores:auto", BM_Native<float>)
                ->Args({n, std::int64_t(p), t, std::int64_t(Stores::automatic)});
            // Beside automatic, the other kind of store: ordinary where automatic streams,
            // streaming where it does not.
            const bool streams = n * 12 >= std::int64_t(vqm::native::kStreamingThresholdBytes);
            const Stores other = streams ? Stores::cached : Stores::streaming;
            reg(name + (streams ? "/stores:cached" : "/stores:streaming"), BM_Native<float>)
                ->Args({n, std::int64_t(p), t, std::int64_t(other)});
        });
        for (std::int64_t t : threadCounts()) {
            const std::string th = "/threads:" + std::to_string(t);
            reg("glm_mat3/" + size + th, BM_GlmMat3)->Args({n, t});
            reg("glm_mat4/" + size + th, BM_GlmMat4)->Args({n, t});
#if VQM_BENCH_HAVE_EIGEN
            reg("eigen_affine3f/" + size + th, BM_EigenAffine)->Args({n, t});
#endif
        }
    }
#if VQM_BENCH_HAVE_PCL
    vqm::bench::registerPclBenchmarks(kSizes, threadCounts(), pool());
#endif
    // Double: memcpy of the same bytes, the reference, and the portable and best paths.
    for (std::int64_t n : {kM, 16 * kM}) {
        const std::string size = std::to_string(n / kM) + "M";
        for (std::int64_t t : threadCounts())
            reg("memcpy/double/" + size + "/threads:" + std::to_string(t), BM_Memcpy)
                ->Args({n, t, 8});
        reg("reference/double/" + size, BM_Reference<double>)->Args({n});
        for (Path p : {Path::portable, vqm::native::bestPath()}) {
            for (std::int64_t t : threadCounts()) {
                const std::string name = std::string("native/") + vqm::native::pathName(p) +
                                         "/double/" + size + "/threads:" + std::to_string(t) +
                                         "/stores:auto";
                reg(name, BM_Native<double>)
                    ->Args({n, std::int64_t(p), t, std::int64_t(Stores::automatic)});
            }
            if (p == vqm::native::bestPath()) break;
        }
    }
    // vec4 layout (16 bytes in and out per point).
    forPathsAndThreads([](Path p, std::int64_t t) {
        reg(std::string("native_vec4/") + vqm::native::pathName(p) +
                "/float/16M/threads:" + std::to_string(t),
            BM_NativeVec4)
            ->Args({16 * kM, std::int64_t(p), t});
    });
    // Small batches: where splitting starts to pay (kDefaultMinPointsPerThread).
    for (std::int64_t n : {1024, 8192, 32768, 65536, 131072, 262144, 524288, 1048576})
        for (std::int64_t t : threadCounts())
            reg("native_small/" + std::to_string(n) + "/threads:" + std::to_string(t),
                BM_NativeSmall)
                ->Args({n, t});
    // Hierarchy.
    reg("hierarchy/reference/10000x64", BM_HierarchyReference);
    forPathsAndThreads([](Path p, std::int64_t t) {
        reg(std::string("hierarchy/native/") + vqm::native::pathName(p) +
                "/10000x64/threads:" + std::to_string(t),
            BM_HierarchyNative)
            ->Args({std::int64_t(p), t});
    });
    for (std::int64_t t : threadCounts())
        reg("hierarchy/glm_mat4/10000x64/threads:" + std::to_string(t), BM_HierarchyMat4)
            ->Args({t});
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    registerAll();
    benchmark::AddCustomContext("vqm.native.best_path",
                                vqm::native::pathName(vqm::native::bestPath()));
    benchmark::AddCustomContext("vqm.native.pool_threads", std::to_string(pool().threadCount()));
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
