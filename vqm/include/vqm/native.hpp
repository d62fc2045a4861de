// The native CPU path: the reference's jobs (vqm/jobs.hpp), run for throughput by
// native::run(job, options). The job struct is the reference's; Options holds what only this
// back end needs (threads, instruction set, stores).
//
// What differs from the reference, and why it is still the same job:
//   - Points are transformed by the affine 3x4 [R M | v], computed once per job in double
//     (MATH.md 3.2, 3.7), instead of by the quaternion sandwich per point. Results agree with the
//     reference within float rounding, not bit for bit (tests/test_native.cpp states the bound).
//   - Work is spread over a persistent ThreadPool (no thread is created per call) and small
//     batches run inline on the calling thread.
//   - The kernels are vectorised: packed x,y,z are deinterleaved in blocks of 4 to 16 points
//     with blends and permutes. Which instruction set runs is chosen at run time (Path); every
//     binary ships the portable path, so nothing here needs -march=native.
//   - Huge outputs may be written with non-temporal (streaming) stores, which skip the read
//     that an ordinary store makes of each destination cache line (Stores).
//
// Validation and errors are the reference's: native::validate(job, options) returns exactly the
// Status that job.validate() would, plus Errc::unsupported when `options` asks for a path this
// CPU or build cannot run. native::run() validates first and leaves outputs untouched on
// failure; it allocates nothing except what the reference allocates (the hierarchy levels when
// `levels` is null).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "vqm/hierarchy.hpp"
#include "vqm/jobs.hpp"
#include "vqm/result.hpp"
#include "vqm/vqm.hpp"

namespace vqm::native {

// Instruction-set paths. `automatic` picks the widest that pathSupported() allows.
enum class Path : std::uint8_t {
    automatic,
    portable,  // plain C++ in blocks the compiler vectorises for the baseline target (SSE2 on
               // x86-64)
    avx2,      // AVX2 + FMA, 8 floats / 4 doubles per vector (x86-64 only)
    avx512,    // AVX-512 F/VL/DQ + FMA, 16 floats / 8 doubles per vector (x86-64 only)
};

// "automatic", "portable", "avx2", "avx512".
const char* pathName(Path path) noexcept;
// True when `path` was compiled into this build and the running CPU (and OS) supports it.
// `automatic` and `portable` are always supported.
bool pathSupported(Path path) noexcept;
// The path that `automatic` resolves to on this machine for points (the hierarchy job may pick
// a narrower one, see LocalToModelJob).
Path bestPath() noexcept;
// Every concrete path (not `automatic`) that pathSupported() accepts, narrowest first.
std::vector<Path> supportedPaths();

// How outputs are written. Streaming (non-temporal) stores skip the read of each destination
// line that an ordinary store makes, 36 bytes of traffic per packed float point instead of 24,
// but leave the result out of the cache. They apply to packed x,y,z output (stride 3) only:
// other layouts, the up to 15 points before the first 64-byte aligned block of each piece, and
// the tail use ordinary stores. Results are bit-identical either way.
enum class Stores : std::uint8_t {
    automatic,  // streaming when the output spans at least kStreamingThresholdBytes and the job
                // is not in place (in place, the lines are in cache already)
    cached,     // ordinary stores: the output stays in cache for whoever reads it next
    streaming,  // streaming wherever the layout allows
};
// Above this many output bytes a result cannot stay in the last-level cache of a typical
// desktop or server part anyway, so reading it in before overwriting it is wasted bandwidth.
inline constexpr std::size_t kStreamingThresholdBytes = std::size_t(32) << 20;

// A fixed set of worker threads that the native jobs share. The calling thread takes part in
// every parallelFor, so a pool of N threads starts N - 1 workers. Workers sleep on a condition
// variable between calls. One parallelFor runs at a time per pool: a call made while another is
// in progress (from another thread, or from inside a task) runs inline on its caller instead of
// waiting, so nesting cannot deadlock. Non-copyable, non-movable; the destructor joins the
// workers (it must not run while a parallelFor is in progress).
class ThreadPool {
  public:
    // `threads`: total threads including the caller; 0 means std::thread::hardware_concurrency()
    // (at least 1). Throws std::system_error if a worker cannot be started.
    explicit ThreadPool(unsigned threads = 0);
    ~ThreadPool();
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    unsigned threadCount() const noexcept;

    // task(context, begin, end) over [0, count) in pieces of `grain` items (the last may be
    // shorter), on at most `maxThreads` threads (0: all) including the caller, handed out
    // dynamically so a thread slowed by other load takes fewer pieces. Returns when every piece
    // is done; the completion of every task happens-before the return. `task` must not throw.
    using Task = void (*)(void* context, std::size_t begin, std::size_t end) noexcept;
    void parallelFor(std::size_t count, std::size_t grain, unsigned maxThreads, Task task,
                     void* context) noexcept;

  private:
    struct State;
    std::unique_ptr<State> state_;
};

// The pool the jobs use when Options::pool is null: hardware_concurrency() threads, started on
// first use and joined at exit.
ThreadPool& defaultPool();

// A batch is split over min(threads, items / minimum) threads; below two minimums it runs inline
// on the caller. The minimums are where a second thread starts to pay for waking a worker; a
// joint costs far more than a point, so its minimum is far lower (bench/NOTES.md, native_small).
inline constexpr std::size_t kDefaultMinPointsPerThread = 262144;
inline constexpr std::size_t kDefaultMinJointsPerThread = 4096;

struct Options {
    ThreadPool* pool = nullptr;         // null: defaultPool()
    unsigned maxThreads = 0;            // 0: every thread of the pool; 1: the calling thread only
    std::size_t minItemsPerThread = 0;  // points or joints; 0: kDefaultMinPointsPerThread or
                                        // kDefaultMinJointsPerThread
    Path path = Path::automatic;
    Stores stores = Stores::automatic;
};

// vqm::TransformPointsJob (vqm/jobs.hpp) on this path: the same outputs and rules (only x, y, z
// of each output record are written; in place allowed, any other overlap refused).
//
// Accuracy: each output coordinate is within a few units of rounding of the exact result,
// measured against |v| + ||M|| |r| (see tests/test_native.cpp for the bound that is checked).
//
// validate() fails as job.validate() does, and with unsupported when !pathSupported(path).
template <typename T>
Status validate(const TransformPointsJob<T>& job, const Options& options = {});
template <typename T>
Status run(const TransformPointsJob<T>& job, const Options& options = {});

// vqm::LocalToModelJob (vqm/jobs.hpp) on this path. Instances are spread over the pool; inside a
// thread, groups of 4 to 16 instances are composed side by side, one per vector lane. The
// arithmetic is the reference's compose() in the same order, so results differ from it only
// where the compiler fuses a multiply-add. Path::automatic runs the AVX2 kernel where the CPU has
// it, even when AVX-512 is there too (the faster of the two where it was measured:
// bench/NOTES.md); ask for Path::avx512 explicitly to run that one.
//
// validate() fails as job.validate() does, and with unsupported when !pathSupported(path).
template <typename T>
Status validate(const LocalToModelJob<T>& job, const Options& options = {});
template <typename T>
Status run(const LocalToModelJob<T>& job, const Options& options = {});

// Built for float and double (vqm/src/native.cpp).
extern template Status validate<float>(const TransformPointsJob<float>&, const Options&);
extern template Status validate<double>(const TransformPointsJob<double>&, const Options&);
extern template Status run<float>(const TransformPointsJob<float>&, const Options&);
extern template Status run<double>(const TransformPointsJob<double>&, const Options&);
extern template Status validate<float>(const LocalToModelJob<float>&, const Options&);
extern template Status validate<double>(const LocalToModelJob<double>&, const Options&);
extern template Status run<float>(const LocalToModelJob<float>&, const Options&);
extern template Status run<double>(const LocalToModelJob<double>&, const Options&);

}  // namespace vqm::native
