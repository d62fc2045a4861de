// PCL's pcl::transformPointCloud (pcl/common/transforms.h) on pcl::PointCloud<pcl::PointXYZ>,
// the point type PCL users transform. PointXYZ is x, y, z and a padding float (16 bytes, SSE
// aligned), so each point moves 16 bytes in and 16 out: rows count 32 bytes per point (what the
// memory system really moves; compare items/s with the packed rows, bytes/s with the roofline).
//
//   copy_all   transformPointCloud(in, out, T): the default copy_all_fields = true first copies
//              the whole cloud into `out` (cloud_out.assign), then transforms it: what a caller
//              of the default gets.
//   xyz_only   transformPointCloud(in, out, T, false): `out` is only resized (already the right
//              size here, so no copy), then transformed: PCL at its fastest.
//
// PCL transforms one cloud on one thread. With t threads the cloud is t clouds of n/t points,
// one per pool thread (what a caller splitting the work by hand would do), so the 2-thread rows
// are comparable with the native path's and the GLM loop's 2-thread rows.
#include "bench_pcl.hpp"

#include <benchmark/benchmark.h>

#include <pcl/common/transforms.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "vqm/vqm.hpp"

#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace vqm::bench {
namespace {

constexpr std::int64_t kM = 1 << 20;

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// The input and output clouds of one (points, threads) shape, made once and reused.
struct Clouds {
    std::vector<Cloud> in, out;
};

Clouds& clouds(std::size_t n, unsigned parts) {
    // One shape at a time: 64M points are 1 GiB per side.
    static std::pair<std::size_t, unsigned> shape{0, 0};
    static Clouds c;
    if (shape != std::pair{n, parts}) {
        c = Clouds{};
        c.in.resize(parts);
        c.out.resize(parts);
        std::mt19937 gen(12345);
        std::uniform_real_distribution<float> d(-50.0f, 50.0f);
        for (unsigned p = 0; p < parts; ++p) {
            const std::size_t count = n / parts + (p < n % parts ? 1 : 0);
            c.in[p].resize(count);
            for (auto& pt : c.in[p]) pt = pcl::PointXYZ(d(gen), d(gen), d(gen));
            c.in[p].is_dense = true;
            c.out[p] = c.in[p];  // sized and faulted in
        }
        shape = {n, parts};
    }
    return c;
}

// The benchmarks' transform (bench_cpu.cpp's benchTransform) as the 4x4 affine PCL takes.
Eigen::Affine3f pclTransform() {
    const auto q = vqm::quatAxisAngle(vqm::Vec3<double>(1, 2, 3), 0.7).value();
    vqm::Mat3<double> M = vqm::diagonal(vqm::Vec3<double>(1.5, 0.5, 2.0));
    M[1][0] = 0.25;
    const glm::mat4 m = vqm::toMatrix(vqm::VQMd(vqm::Vec3<double>(1, -2, 3), q, M).cast<float>());
    Eigen::Affine3f t = Eigen::Affine3f::Identity();
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 3; ++r) t.matrix()(r, c) = m[c][r];
    return t;
}

struct Run {
    Clouds* clouds;
    Eigen::Affine3f transform;
    bool copyAll;
    static void part(void* ctx, std::size_t b, std::size_t e) noexcept {
        auto* r = static_cast<Run*>(ctx);
        for (std::size_t p = b; p < e; ++p)
            pcl::transformPointCloud(r->clouds->in[p], r->clouds->out[p], r->transform, r->copyAll);
    }
};

// Args: points, threads, copy_all_fields.
void BM_PclTransform(benchmark::State& state, vqm::native::ThreadPool* pool) {
    const auto n = static_cast<std::size_t>(state.range(0));
    const auto threads = static_cast<unsigned>(state.range(1));
    Run run{&clouds(n, threads), pclTransform(), state.range(2) != 0};
    for (auto _ : state) {
        if (threads <= 1)
            Run::part(&run, 0, 1);
        else
            pool->parallelFor(threads, 1, threads, &Run::part, &run);
        benchmark::ClobberMemory();
    }
    state.SetItemsProcessed(state.iterations() * state.range(0));
    state.SetBytesProcessed(state.iterations() * state.range(0) * 2 *
                            std::int64_t(sizeof(pcl::PointXYZ)));
}

}  // namespace

void registerPclBenchmarks(std::span<const std::int64_t> sizes,
                           std::span<const std::int64_t> threadCounts,
                           vqm::native::ThreadPool& pool) {
    static_assert(sizeof(pcl::PointXYZ) == 16);
    for (std::int64_t n : sizes)
        for (std::int64_t copyAll : {1, 0})
            for (std::int64_t t : threadCounts)
                benchmark::RegisterBenchmark(
                    (std::string("pcl_transform/") + (copyAll ? "copy_all/" : "xyz_only/") +
                     std::to_string(n / kM) + "M/threads:" + std::to_string(t))
                        .c_str(),
                    BM_PclTransform, &pool)
                    ->Args({n, t, copyAll})
                    ->UseRealTime()
                    ->Unit(benchmark::kMicrosecond);
}

}  // namespace vqm::bench
