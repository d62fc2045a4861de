// The persistent thread pool of the native path.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "vqm/native.hpp"

namespace vqm::native {

// Work is handed out through one atomic cursor holding (generation << 32 | next piece). A
// worker that wakes late, after its generation has finished and a new one has started, sees
// the generation change and stops before it can run a piece of the new call with the old
// task; so no call ever waits for a sleeping worker, only for pieces that are running.
struct ThreadPool::State {
    std::mutex submit;  // held for the whole of one parallelFor
    std::mutex m;       // guards the fields below up to `stop`
    std::condition_variable wake;
    std::condition_variable finished;
    std::uint32_t generation = 0;
    unsigned wanted = 0;  // workers 0 .. wanted-1 take part in this generation
    Task task = nullptr;
    void* context = nullptr;
    std::size_t count = 0;
    std::size_t grain = 1;
    std::uint64_t pieces = 0;
    bool stop = false;

    std::atomic<std::uint64_t> cursor{0};
    std::atomic<std::uint64_t> done{0};  // pieces completed in the current generation
    std::vector<std::thread> workers;

    // Runs pieces of generation `gen` until none is left; returns how many it ran.
    void work(std::uint32_t gen, Task t, void* ctx, std::size_t n, std::size_t g,
              std::uint64_t total) noexcept {
        std::uint64_t cur = cursor.load(std::memory_order_relaxed);
        while (true) {
            if (static_cast<std::uint32_t>(cur >> 32) != gen) return;
            const std::uint64_t piece = cur & 0xffffffffu;
            if (piece >= total) return;
            if (!cursor.compare_exchange_weak(cur, cur + 1, std::memory_order_relaxed)) continue;
            const std::size_t b = static_cast<std::size_t>(piece) * g;
            t(ctx, b, std::min(n, b + g));
            if (done.fetch_add(1, std::memory_order_acq_rel) + 1 == total) {
                std::lock_guard<std::mutex> lk(m);
                finished.notify_all();
            }
            cur = cursor.load(std::memory_order_relaxed);
        }
    }

    void workerLoop(unsigned index) noexcept {
        std::uint32_t seen = 0;
        while (true) {
            std::uint32_t gen;
            Task t;
            void* ctx;
            std::size_t n, g;
            std::uint64_t total;
            {
                std::unique_lock<std::mutex> lk(m);
                wake.wait(lk, [&] { return stop || generation != seen; });
                if (stop) return;
                seen = generation;
                if (index >= wanted) continue;
                gen = generation;
                t = task;
                ctx = context;
                n = count;
                g = grain;
                total = pieces;
            }
            work(gen, t, ctx, n, g, total);
        }
    }
};

ThreadPool::ThreadPool(unsigned threads) : state_(std::make_unique<State>()) {
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    try {
        state_->workers.reserve(threads - 1);
        for (unsigned i = 0; i + 1 < threads; ++i)
            state_->workers.emplace_back([s = state_.get(), i] { s->workerLoop(i); });
    } catch (...) {
        {
            std::lock_guard<std::mutex> lk(state_->m);
            state_->stop = true;
        }
        state_->wake.notify_all();
        for (auto& w : state_->workers) w.join();
        throw;
    }
}

ThreadPool::~ThreadPool() {
    {
        std::lock_guard<std::mutex> lk(state_->m);
        state_->stop = true;
    }
    state_->wake.notify_all();
    for (auto& w : state_->workers) w.join();
}

unsigned ThreadPool::threadCount() const noexcept {
    return static_cast<unsigned>(state_->workers.size()) + 1;
}

void ThreadPool::parallelFor(std::size_t count, std::size_t grain, unsigned maxThreads, Task task,
                             void* context) noexcept {
    if (count == 0) return;
    grain = std::max<std::size_t>(grain, 1);
    // The cursor counts pieces in 32 bits.
    constexpr std::uint64_t kMaxPieces = std::numeric_limits<std::uint32_t>::max();
    if ((count - 1) / grain + 1 > kMaxPieces)
        grain = static_cast<std::size_t>((count - 1) / kMaxPieces + 1);
    const std::uint64_t pieces = (count - 1) / grain + 1;
    const unsigned threads = maxThreads == 0 ? threadCount() : std::min(maxThreads, threadCount());
    State& s = *state_;
    std::unique_lock<std::mutex> busy(s.submit, std::try_to_lock);
    if (threads <= 1 || pieces == 1 || !busy.owns_lock()) {
        task(context, 0, count);  // one thread's worth, or the pool is in use: run here
        return;
    }
    std::uint32_t gen;
    {
        std::lock_guard<std::mutex> lk(s.m);
        gen = ++s.generation;
        s.wanted = static_cast<unsigned>(std::min<std::uint64_t>(threads - 1, pieces - 1));
        s.task = task;
        s.context = context;
        s.count = count;
        s.grain = grain;
        s.pieces = pieces;
        s.done.store(0, std::memory_order_relaxed);
        s.cursor.store(std::uint64_t(gen) << 32, std::memory_order_relaxed);
    }
    s.wake.notify_all();
    s.work(gen, task, context, count, grain, pieces);
    std::unique_lock<std::mutex> lk(s.m);
    s.finished.wait(lk, [&] { return s.done.load(std::memory_order_acquire) == pieces; });
}

ThreadPool& defaultPool() {
    static ThreadPool pool(0);
    return pool;
}

}  // namespace vqm::native
