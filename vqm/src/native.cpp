// The native jobs: validation (the reference's), path selection, and splitting work over the
// pool. The kernels live in native_portable.cpp, native_avx2.cpp and native_avx512.cpp.
#include "vqm/native.hpp"

#include <algorithm>
#include <cstring>
#include <optional>
#include <string>
#include <utility>

#include "native_kernels.hpp"

namespace vqm::native {
namespace {

struct Cpu {
    bool avx2 = false;
    bool avx512 = false;
};

Cpu detectCpu() noexcept {
    Cpu cpu;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    // libgcc's checks include the OS's XSAVE support for the wider registers.
    __builtin_cpu_init();
    cpu.avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    cpu.avx512 = cpu.avx2 && __builtin_cpu_supports("avx512f") &&
                 __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
#endif
    return cpu;
}

const Cpu& cpu() noexcept {
    static const Cpu c = detectCpu();
    return c;
}

const detail::Kernels* kernelsFor(Path path) noexcept {
    switch (path) {
        case Path::automatic:
            return kernelsFor(bestPath());
        case Path::portable:
            return &detail::portableKernels();
        case Path::avx2:
            return cpu().avx2 ? detail::avx2Kernels() : nullptr;
        case Path::avx512:
            return cpu().avx512 ? detail::avx512Kernels() : nullptr;
    }
    return nullptr;
}

// `automatic` for the hierarchy: AVX2 where it runs. The AVX-512 kernel does the same work in
// 16 lanes, but its 16x16 transposes and register spills cost more than the wider lanes save
// where 512-bit operations are split in two (bench/NOTES.md, CPU native path, hierarchy); an
// explicit Path::avx512 still runs it.
Path hierarchyPath(Path requested) noexcept {
    if (requested != Path::automatic) return requested;
    return cpu().avx2 && detail::avx2Kernels() ? Path::avx2 : bestPath();
}

Error unsupportedPath(Path path) {
    return makeError(Errc::unsupported, std::string("native path ") + pathName(path) +
                                            " is not supported by this CPU or build (best: " +
                                            pathName(bestPath()) + ")");
}

// How many threads a batch of `items` deserves, and the piece size for the pool.
struct Split {
    unsigned threads = 1;
    std::size_t grain = 0;
};

Split split(const Options& o, ThreadPool& pool, std::size_t items, std::size_t align,
            std::size_t defaultMinItems) {
    const std::size_t minItems = o.minItemsPerThread ? o.minItemsPerThread : defaultMinItems;
    const unsigned cap =
        o.maxThreads == 0 ? pool.threadCount() : std::min(o.maxThreads, pool.threadCount());
    Split s;
    s.threads = static_cast<unsigned>(
        std::clamp<std::size_t>(items / std::max<std::size_t>(minItems, 1), 1, cap));
    if (s.threads > 1) {
        // About 8 pieces per thread: enough for a thread slowed by other load to hand work to
        // the others, few enough that each piece is a long sequential stream.
        std::size_t g = std::max(items / (std::size_t(s.threads) * 8), minItems / 2);
        s.grain = (g + align - 1) / align * align;
    }
    return s;
}

ThreadPool& poolOf(const Options& o) {
    return o.pool ? *o.pool : defaultPool();
}

// The affine [R M | v] of a transform, computed in double. mat3_cast of q as stored (not
// renormalised) is exactly the linear map of GLM's q * v that the reference applies.
template <typename T>
detail::Affine<T> affineOf(const BasicVQM<T>& t) {
    const Quat<double> q = quatWXYZ<double>(t.q().w, t.q().x, t.q().y, t.q().z);
    const Mat3<double> A = glm::mat3_cast(q) * Mat3<double>(t.M());
    detail::Affine<T> a;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) a.m[4 * r + c] = static_cast<T>(A[c][r]);
        a.m[4 * r + 3] = t.v()[r];
    }
    return a;
}

// The normal matrix R M^-T (zero translation), in double where that stays finite. validate()
// has already checked, in T as the reference does, that M is invertible.
template <typename T>
detail::Affine<T> normalAffineOf(const BasicVQM<T>& t) {
    const Quat<double> q = quatWXYZ<double>(t.q().w, t.q().x, t.q().y, t.q().z);
    const Mat3<double> Md(t.M());
    Mat3<double> N = glm::mat3_cast(q) * glm::transpose(glm::inverse(Md));
    if (!vqm::detail::finite(N) || glm::determinant(Md) == 0.0)
        N = Mat3<double>(normalMatrix(t).value());
    detail::Affine<T> a;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) a.m[4 * r + c] = static_cast<T>(N[c][r]);
    return a;
}

template <typename T>
struct PointsTask {
    detail::PointKernel<T> kernel;
    const detail::Affine<T>* affine;
    const T* in;
    std::size_t inStride;
    T* out;
    std::size_t outStride;
    bool normalize;
    bool stream;

    static void run(void* context, std::size_t begin, std::size_t end) noexcept {
        const auto& t = *static_cast<const PointsTask*>(context);
        t.kernel(*t.affine, t.in + begin * t.inStride, t.inStride, t.out + begin * t.outStride,
                 t.outStride, end - begin, t.normalize, t.stream);
    }
};

template <typename T>
void runPoints(const Options& o, const detail::Kernels& k, const detail::Affine<T>& a,
               const StridedPoints<const T>& in, const StridedPoints<T>& out, bool normalize) {
    if (in.count == 0) return;
    const bool inPlace = static_cast<const void*>(in.data) == static_cast<const void*>(out.data);
    bool stream = false;
    switch (o.stores) {
        case Stores::automatic:
            stream = !inPlace && out.extent() * sizeof(T) >= kStreamingThresholdBytes;
            break;
        case Stores::cached:
            break;
        case Stores::streaming:
            stream = true;
            break;
    }
    PointsTask<T> task{k.points<T>(), &a,         in.data,   in.stride,
                       out.data,      out.stride, normalize, stream};
    ThreadPool* pool = nullptr;
    Split s;
    if (o.maxThreads != 1) {
        pool = &poolOf(o);
        // Pieces of 64 points keep each piece's packed output 64-byte aligned when the first is.
        s = split(o, *pool, in.count, 64, kDefaultMinPointsPerThread);
    }
    if (s.threads <= 1)
        PointsTask<T>::run(&task, 0, in.count);
    else
        pool->parallelFor(in.count, s.grain, s.threads, &PointsTask<T>::run, &task);
}

// True when BasicVQM<T> is laid out as detail::layout says: a transform with a distinct value in
// every component, read back through its bytes.
template <typename T>
bool layoutMatches() noexcept {
    namespace L = detail::layout;
    if (sizeof(BasicVQM<T>) != 16 * sizeof(T)) return false;
    const Mat3<T> M(T(7), T(8), T(9), T(10), T(11), T(12), T(13), T(14), T(15));
    const BasicVQM<T> t(typename BasicVQM<T>::Unchecked{}, Vec3<T>(T(0), T(1), T(2)),
                        quatWXYZ(T(3), T(4), T(5), T(6)), M);
    T raw[16];
    std::memcpy(raw, &t, sizeof raw);
    const int pos[16] = {L::kV,     L::kV + 1, L::kV + 2, L::kQW,    L::kQX,    L::kQY,
                         L::kQZ,    L::kM,     L::kM + 1, L::kM + 2, L::kM + 3, L::kM + 4,
                         L::kM + 5, L::kM + 6, L::kM + 7, L::kM + 8};
    for (int k = 0; k < 16; ++k)
        if (!(raw[pos[k]] == T(k))) return false;
    return true;
}

template <typename T>
bool packedLayout() noexcept {
    static const bool packed = layoutMatches<T>();
    return packed;
}

template <typename T>
struct HierarchyTask {
    detail::HierarchyKernel<T> kernel;
    const std::int32_t* parents;
    const std::uint32_t* order;
    std::size_t joints;
    const BasicVQM<T>* locals;
    BasicVQM<T>* models;
    bool packed;

    static void run(void* context, std::size_t begin, std::size_t end) noexcept {
        const auto& t = *static_cast<const HierarchyTask*>(context);
        t.kernel(t.parents, t.order, t.joints, t.locals + begin * t.joints,
                 t.models + begin * t.joints, end - begin, t.packed);
    }
};

}  // namespace

const char* pathName(Path path) noexcept {
    constexpr std::pair<Path, const char*> kNames[] = {
        {Path::automatic, "automatic"},
        {Path::portable, "portable"},
        {Path::avx2, "avx2"},
        {Path::avx512, "avx512"},
    };
    for (const auto& [p, name] : kNames)
        if (p == path) return name;
    return "unknown";
}

bool pathSupported(Path path) noexcept {
    return kernelsFor(path) != nullptr;
}

Path bestPath() noexcept {
    if (kernelsFor(Path::avx512)) return Path::avx512;
    if (kernelsFor(Path::avx2)) return Path::avx2;
    return Path::portable;
}

std::vector<Path> supportedPaths() {
    std::vector<Path> out;
    for (Path p : {Path::portable, Path::avx2, Path::avx512})
        if (pathSupported(p)) out.push_back(p);
    return out;
}

// ---------------------------------------------------------------------------------------------

namespace {

// The reference's checks first, then whether this CPU and build run the requested path.
template <typename Job>
Status validateJob(const Job& job, const Options& options) {
    if (auto s = job.validate(); !s) return s;
    if (!pathSupported(options.path)) return unsupportedPath(options.path);
    return {};
}

}  // namespace

template <typename T>
Status validate(const TransformPointsJob<T>& job, const Options& options) {
    return validateJob(job, options);
}

template <typename T>
Status run(const TransformPointsJob<T>& job, const Options& options) {
    if (auto s = validate(job, options); !s) return s;
    const detail::Kernels& k = *kernelsFor(options.path);
    runPoints(options, k, affineOf(job.transform), job.input, job.output, false);
    if (job.normalsIn.count != 0)
        runPoints(options, k, normalAffineOf(job.transform), job.normalsIn, job.normalsOut, true);
    return {};
}

template <typename T>
Status validate(const LocalToModelJob<T>& job, const Options& options) {
    return validateJob(job, options);
}

template <typename T>
Status run(const LocalToModelJob<T>& job, const Options& options) {
    // Analyse the hierarchy once, then let the reference's validation use it; when the
    // analysis fails, the reference's validate() repeats it and reports its error after the
    // size checks, in the reference's order.
    std::optional<HierarchyLevels> own;
    LocalToModelJob<T> ref = job;
    if (ref.levels == nullptr) {
        if (auto analysed = analyzeHierarchy(job.parents)) {
            own = std::move(analysed).value();
            ref.levels = &*own;
        }
    }
    if (auto s = validate(ref, options); !s) return s;
    const std::size_t joints = job.parents.size();
    if (joints == 0 || job.instances == 0) return {};

    HierarchyTask<T> task{kernelsFor(hierarchyPath(options.path))->hierarchy<T>(),
                          job.parents.data(),
                          ref.levels->order.data(),
                          joints,
                          job.locals.data(),
                          job.models.data(),
                          packedLayout<T>()};
    Split s;
    ThreadPool* pool = nullptr;
    if (options.maxThreads != 1) {
        pool = &poolOf(options);
        s = split(options, *pool, job.instances * joints, 1, kDefaultMinJointsPerThread);
        // The split is in joints; the pool's pieces are whole instances, in multiples of 16 so
        // that every lane group but the last is full.
        s.grain = std::max<std::size_t>((s.grain / joints + 15) / 16 * 16, 16);
    }
    if (s.threads <= 1)
        HierarchyTask<T>::run(&task, 0, job.instances);
    else
        pool->parallelFor(job.instances, s.grain, s.threads, &HierarchyTask<T>::run, &task);
    return {};
}

template Status validate<float>(const TransformPointsJob<float>&, const Options&);
template Status validate<double>(const TransformPointsJob<double>&, const Options&);
template Status run<float>(const TransformPointsJob<float>&, const Options&);
template Status run<double>(const TransformPointsJob<double>&, const Options&);
template Status validate<float>(const LocalToModelJob<float>&, const Options&);
template Status validate<double>(const LocalToModelJob<double>&, const Options&);
template Status run<float>(const LocalToModelJob<float>&, const Options&);
template Status run<double>(const LocalToModelJob<double>&, const Options&);

}  // namespace vqm::native
