// The portable path: plain C++ compiled for the baseline target (SSE2 on x86-64), present in
// every build and the fallback on every CPU.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "native_kernels.hpp"

#if defined(__x86_64__) || defined(_M_X64)
#include <emmintrin.h>  // SSE2 is part of x86-64: streaming stores need no run-time check
#define VQM_NATIVE_SSE2_STREAM 1
#else
#define VQM_NATIVE_SSE2_STREAM 0
#endif

namespace vqm::native::detail {
namespace {

#define VQM_NATIVE_VECTOR_BYTES 16
#define VQM_NATIVE_FMA 0
#define VQM_NATIVE_TRANSPOSE 0
#include "native_generic.inl"
#undef VQM_NATIVE_TRANSPOSE
#undef VQM_NATIVE_FMA
#undef VQM_NATIVE_VECTOR_BYTES

#if VQM_NATIVE_SSE2_STREAM
inline void streamCopy(float* out, const float* buf, int n) {
    for (int k = 0; k < n; k += 4) _mm_stream_ps(out + k, _mm_load_ps(buf + k));
}
inline void streamCopy(double* out, const double* buf, int n) {
    for (int k = 0; k < n; k += 2) _mm_stream_pd(out + k, _mm_load_pd(buf + k));
}
#endif

// Packed x,y,z in blocks of 16 points. Streaming: each block is built in an aligned buffer on
// the stack (it stays in L1) and copied out with 16-byte non-temporal stores.
template <typename T>
void packedKernel(const Affine<T>& a, const T* in, T* out, std::size_t count, bool normalize,
                  bool stream) {
    constexpr int B = 16;
    std::size_t i = 0;
#if VQM_NATIVE_SSE2_STREAM
    if (stream) {
        const int head = packedAlignmentHead(out, 16);
        if (head >= 0) {
            for (; i < std::min<std::size_t>(std::size_t(head), count); ++i)
                transformOne(a, in + 3 * i, out + 3 * i, normalize);
            alignas(16) T buf[3 * B];
            for (; i + B <= count; i += B) {
                blockSoA<T, B>(a, in + 3 * i, 3, buf, 3, normalize);
                streamCopy(out + 3 * i, buf, 3 * B);
            }
            _mm_sfence();  // order the weakly-ordered stores before the caller's release
        }
    }
#else
    (void)stream;
#endif
    for (; i + B <= count; i += B) blockSoA<T, B>(a, in + 3 * i, 3, out + 3 * i, 3, normalize);
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, normalize);
}

template <typename T>
void pointsKernel(const Affine<T>& a, const T* in, std::size_t is, T* out, std::size_t os,
                  std::size_t count, bool normalize, bool stream) noexcept {
    if (is == 3 && os == 3)
        packedKernel(a, in, out, count, normalize, stream);
    else
        stridedKernel(a, in, is, out, os, count, normalize);
}

}  // namespace

const Kernels& portableKernels() noexcept {
    static constexpr Kernels k{&pointsKernel<float>, &pointsKernel<double>, &hierarchyKernel<float>,
                               &hierarchyKernel<double>};
    return k;
}

}  // namespace vqm::native::detail
