// The portable path: plain C++ compiled for the baseline target (SSE2 on x86-64), present in
// every build and the fallback on every CPU.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "native_kernels.hpp"

#if defined(__x86_64__) || defined(_M_X64)
#include <emmintrin.h>  // SSE2 is part of x86-64: no run-time check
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
// x86-64: SSE2 is always there, so the portable path deinterleaves with shuffles, 4 floats or
// 2 doubles per vector (3 vectors per block). Same multiply-add order as transformOne, without
// fusing, so heads and tails give the same bits as the blocks.

inline __m128 madd(__m128 a, __m128 b, __m128 c) {
    return _mm_add_ps(_mm_mul_ps(a, b), c);
}
inline __m128d madd(__m128d a, __m128d b, __m128d c) {
    return _mm_add_pd(_mm_mul_pd(a, b), c);
}

inline __m128 mul(__m128 a, __m128 b) {
    return _mm_mul_ps(a, b);
}
inline __m128d mul(__m128d a, __m128d b) {
    return _mm_mul_pd(a, b);
}
inline __m128 divide(__m128 a, __m128 b) {
    return _mm_div_ps(a, b);
}
inline __m128d divide(__m128d a, __m128d b) {
    return _mm_div_pd(a, b);
}
inline __m128 squareRoot(__m128 a) {
    return _mm_sqrt_ps(a);
}
inline __m128d squareRoot(__m128d a) {
    return _mm_sqrt_pd(a);
}

template <typename V>
inline void affineRows(const V* m, V& x, V& y, V& z, bool normalize) {
    V o[3];
    for (int r = 0; r < 3; ++r)
        o[r] = madd(m[4 * r], x, madd(m[4 * r + 1], y, madd(m[4 * r + 2], z, m[4 * r + 3])));
    if (normalize) {
        const V len = squareRoot(madd(o[2], o[2], madd(o[1], o[1], mul(o[0], o[0]))));
        for (int r = 0; r < 3; ++r) o[r] = divide(o[r], len);
    }
    x = o[0];
    y = o[1];
    z = o[2];
}

// 4 points: x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3.
template <bool kStream>
void packedSse2(const Affine<float>& a, const float* in, float* out, std::size_t count,
                bool normalize) {
    __m128 m[12];
    for (int k = 0; k < 12; ++k) m[k] = _mm_set1_ps(a.m[k]);
    std::size_t i = 0;
    if constexpr (kStream) {
        const auto head = static_cast<std::size_t>(packedAlignmentHead(out, 16));
        for (; i < std::min(head, count); ++i) transformOne(a, in + 3 * i, out + 3 * i, normalize);
    }
    for (; i + 4 <= count; i += 4) {
        const float* p = in + 3 * i;
        const __m128 v0 = _mm_loadu_ps(p), v1 = _mm_loadu_ps(p + 4), v2 = _mm_loadu_ps(p + 8);
        const __m128 t0 = _mm_shuffle_ps(v1, v2, _MM_SHUFFLE(2, 1, 3, 2));  // x2 y2 x3 y3
        const __m128 t1 = _mm_shuffle_ps(v0, v1, _MM_SHUFFLE(1, 0, 2, 1));  // y0 z0 y1 z1
        __m128 x = _mm_shuffle_ps(v0, t0, _MM_SHUFFLE(2, 0, 3, 0));
        __m128 y = _mm_shuffle_ps(t1, t0, _MM_SHUFFLE(3, 1, 2, 0));
        __m128 z = _mm_shuffle_ps(t1, v2, _MM_SHUFFLE(3, 0, 3, 1));
        affineRows(m, x, y, z, normalize);
        const __m128 xy01 = _mm_unpacklo_ps(x, y);                            // x0 y0 x1 y1
        const __m128 xy23 = _mm_unpackhi_ps(x, y);                            // x2 y2 x3 y3
        const __m128 zx = _mm_shuffle_ps(z, x, _MM_SHUFFLE(1, 1, 0, 0));      // z0 z0 x1 x1
        const __m128 yz = _mm_shuffle_ps(y, z, _MM_SHUFFLE(1, 1, 1, 1));      // y1 y1 z1 z1
        const __m128 zx3 = _mm_shuffle_ps(z, x, _MM_SHUFFLE(3, 3, 2, 2));     // z2 z2 x3 x3
        const __m128 yz3 = _mm_shuffle_ps(y, z, _MM_SHUFFLE(3, 3, 3, 3));     // y3 y3 z3 z3
        const __m128 o0 = _mm_shuffle_ps(xy01, zx, _MM_SHUFFLE(2, 0, 1, 0));  // x0 y0 z0 x1
        const __m128 o1 = _mm_shuffle_ps(yz, xy23, _MM_SHUFFLE(1, 0, 2, 0));  // y1 z1 x2 y2
        const __m128 o2 = _mm_shuffle_ps(zx3, yz3, _MM_SHUFFLE(2, 0, 2, 0));  // z2 x3 y3 z3
        float* q = out + 3 * i;
        if constexpr (kStream) {
            _mm_stream_ps(q, o0);
            _mm_stream_ps(q + 4, o1);
            _mm_stream_ps(q + 8, o2);
        } else {
            _mm_storeu_ps(q, o0);
            _mm_storeu_ps(q + 4, o1);
            _mm_storeu_ps(q + 8, o2);
        }
    }
    if constexpr (kStream) _mm_sfence();  // order the weakly-ordered stores before the release
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, normalize);
}

// 2 points: x0 y0 | z0 x1 | y1 z1.
template <bool kStream>
void packedSse2(const Affine<double>& a, const double* in, double* out, std::size_t count,
                bool normalize) {
    __m128d m[12];
    for (int k = 0; k < 12; ++k) m[k] = _mm_set1_pd(a.m[k]);
    std::size_t i = 0;
    if constexpr (kStream) {
        const auto head = static_cast<std::size_t>(packedAlignmentHead(out, 16));
        for (; i < std::min(head, count); ++i) transformOne(a, in + 3 * i, out + 3 * i, normalize);
    }
    for (; i + 2 <= count; i += 2) {
        const double* p = in + 3 * i;
        const __m128d v0 = _mm_loadu_pd(p), v1 = _mm_loadu_pd(p + 2), v2 = _mm_loadu_pd(p + 4);
        __m128d x = _mm_shuffle_pd(v0, v1, 0x2);  // v0[0], v1[1]
        __m128d y = _mm_shuffle_pd(v0, v2, 0x1);  // v0[1], v2[0]
        __m128d z = _mm_shuffle_pd(v1, v2, 0x2);  // v1[0], v2[1]
        affineRows(m, x, y, z, normalize);
        const __m128d o0 = _mm_shuffle_pd(x, y, 0x0);  // x0 y0
        const __m128d o1 = _mm_shuffle_pd(z, x, 0x2);  // z0 x1
        const __m128d o2 = _mm_shuffle_pd(y, z, 0x3);  // y1 z1
        double* q = out + 3 * i;
        if constexpr (kStream) {
            _mm_stream_pd(q, o0);
            _mm_stream_pd(q + 2, o1);
            _mm_stream_pd(q + 4, o2);
        } else {
            _mm_storeu_pd(q, o0);
            _mm_storeu_pd(q + 2, o1);
            _mm_storeu_pd(q + 4, o2);
        }
    }
    if constexpr (kStream) _mm_sfence();
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, normalize);
}

template <typename T>
void packedKernel(const Affine<T>& a, const T* in, T* out, std::size_t count, bool normalize,
                  bool stream) {
    if (stream && packedAlignmentHead(out, 16) >= 0)
        packedSse2<true>(a, in, out, count, normalize);
    else
        packedSse2<false>(a, in, out, count, normalize);
}
#else
// Elsewhere: blocks of 16 points through structure-of-arrays temporaries, vectorised by the
// compiler for whatever the target has; ordinary stores.
template <typename T>
void packedKernel(const Affine<T>& a, const T* in, T* out, std::size_t count, bool normalize,
                  bool) {
    constexpr int B = 16;
    std::size_t i = 0;
    for (; i + B <= count; i += B) blockSoA<T, B>(a, in + 3 * i, 3, out + 3 * i, 3, normalize);
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, normalize);
}
#endif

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
