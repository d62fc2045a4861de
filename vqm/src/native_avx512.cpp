// The AVX-512 path (x86-64, AVX-512 F/VL/DQ + FMA): 16 floats or 8 doubles per vector, masks
// for blends and for the vec4 layout's untouched w. Compiled with a target pragma, not a
// command-line flag, and only called after the CPU has been checked.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "native_kernels.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define VQM_NATIVE_AVX512 1
// GCC 12's AVX-512 headers trip -Wuninitialized on their own _mm512_undefined_*() (GCC bug
// 105593); the diagnostics are located in the header, so silence them for it alone.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>
#pragma GCC diagnostic pop
#else
#define VQM_NATIVE_AVX512 0
#endif

#if VQM_NATIVE_AVX512

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512vl,avx512dq,avx2,fma"))), \
                             apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl,avx512dq,avx2,fma")
#endif

namespace vqm::native::detail {
namespace {

// ---- transposes for the hierarchy: 16 floats / 8 doubles transforms <-> 16 component vectors

using LaneFloat = __m512;
using LaneDouble = __m512d;

// 16x16 floats: out[c] lane r = in[r] lane c. Unpack pairs, 4x4 within 128-bit blocks, then
// two rounds of block shuffles.
inline void transpose16(const __m512* r, __m512* out) {
    __m512 t[16], u[16];
    for (int i = 0; i < 8; ++i) {
        t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    // u[4i + j], block b: rows 4i .. 4i+3 of column 4b + j.
    for (int i = 0; i < 4; ++i) {
        u[4 * i + 0] = _mm512_shuffle_ps(t[4 * i + 0], t[4 * i + 2], 0x44);
        u[4 * i + 1] = _mm512_shuffle_ps(t[4 * i + 0], t[4 * i + 2], 0xEE);
        u[4 * i + 2] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0x44);
        u[4 * i + 3] = _mm512_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0xEE);
    }
    for (int j = 0; j < 4; ++j) {
        const __m512 a0 = _mm512_shuffle_f32x4(u[j], u[4 + j], 0x88);
        const __m512 a1 = _mm512_shuffle_f32x4(u[j], u[4 + j], 0xDD);
        const __m512 a2 = _mm512_shuffle_f32x4(u[8 + j], u[12 + j], 0x88);
        const __m512 a3 = _mm512_shuffle_f32x4(u[8 + j], u[12 + j], 0xDD);
        out[j] = _mm512_shuffle_f32x4(a0, a2, 0x88);
        out[8 + j] = _mm512_shuffle_f32x4(a0, a2, 0xDD);
        out[4 + j] = _mm512_shuffle_f32x4(a1, a3, 0x88);
        out[12 + j] = _mm512_shuffle_f32x4(a1, a3, 0xDD);
    }
}

// 8x8 doubles.
inline void transpose8(const __m512d* r, __m512d* out) {
    __m512d t[8];
    for (int i = 0; i < 4; ++i) {
        t[2 * i] = _mm512_unpacklo_pd(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_pd(r[2 * i], r[2 * i + 1]);
    }
    // t[2i + j], block b: rows 2i, 2i+1 of column 2b + j.
    for (int j = 0; j < 2; ++j) {
        const __m512d a0 = _mm512_shuffle_f64x2(t[j], t[2 + j], 0x88);
        const __m512d a1 = _mm512_shuffle_f64x2(t[j], t[2 + j], 0xDD);
        const __m512d a2 = _mm512_shuffle_f64x2(t[4 + j], t[6 + j], 0x88);
        const __m512d a3 = _mm512_shuffle_f64x2(t[4 + j], t[6 + j], 0xDD);
        out[j] = _mm512_shuffle_f64x2(a0, a2, 0x88);
        out[4 + j] = _mm512_shuffle_f64x2(a0, a2, 0xDD);
        out[2 + j] = _mm512_shuffle_f64x2(a1, a3, 0x88);
        out[6 + j] = _mm512_shuffle_f64x2(a1, a3, 0xDD);
    }
}

inline void transposeIn(__m512 (&c)[16], const float* first, std::size_t stride, int n) {
    __m512 r[16];
    for (int l = 0; l < 16; ++l)
        r[l] = _mm512_loadu_ps(first + static_cast<std::size_t>(l < n ? l : 0) * stride);
    transpose16(r, c);
}
inline void transposeOut(const __m512 (&c)[16], float* first, std::size_t stride, int n) {
    __m512 r[16];
    transpose16(c, r);
    for (int l = 0; l < n; ++l)
        _mm512_storeu_ps(first + static_cast<std::size_t>(l) * stride, r[l]);
}
inline void transposeIn(__m512d (&c)[16], const double* first, std::size_t stride, int n) {
    __m512d lo[8], hi[8];
    for (int l = 0; l < 8; ++l) {
        const double* p = first + static_cast<std::size_t>(l < n ? l : 0) * stride;
        lo[l] = _mm512_loadu_pd(p);
        hi[l] = _mm512_loadu_pd(p + 8);
    }
    transpose8(lo, c);
    transpose8(hi, c + 8);
}
inline void transposeOut(const __m512d (&c)[16], double* first, std::size_t stride, int n) {
    __m512d lo[8], hi[8];
    transpose8(c, lo);
    transpose8(c + 8, hi);
    for (int l = 0; l < n; ++l) {
        double* p = first + static_cast<std::size_t>(l) * stride;
        _mm512_storeu_pd(p, lo[l]);
        _mm512_storeu_pd(p + 8, hi[l]);
    }
}

#define VQM_NATIVE_VECTOR_BYTES 64
#define VQM_NATIVE_FMA 1
#define VQM_NATIVE_TRANSPOSE 1
#include "native_generic.inl"
#undef VQM_NATIVE_TRANSPOSE
#undef VQM_NATIVE_FMA
#undef VQM_NATIVE_VECTOR_BYTES

constexpr Interleave<16> kF = makeInterleave<16>();  // floats
constexpr Interleave<8> kD = makeInterleave<8>();    // doubles

inline __m512i lanes16(const std::array<int, 16>& idx) {
    return _mm512_loadu_si512(idx.data());
}
inline __m512i lanes8(const std::array<int, 8>& idx) {
    return _mm512_cvtepi32_epi64(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(idx.data())));
}

// Shuffle constants for one element type, loaded once per kernel call.
struct ShuffleF {
    __m512i g[3], s[3];
    ShuffleF() {
        for (int c = 0; c < 3; ++c) {
            g[c] = lanes16(kF.gather[c]);
            s[c] = lanes16(kF.scatter[c]);
        }
    }
};
struct ShuffleD {
    __m512i g[3], s[3];
    ShuffleD() {
        for (int c = 0; c < 3; ++c) {
            g[c] = lanes8(kD.gather[c]);
            s[c] = lanes8(kD.scatter[c]);
        }
    }
};

inline __m512 fma3(const __m512* m, __m512 x, __m512 y, __m512 z) {
    return _mm512_fmadd_ps(m[0], x, _mm512_fmadd_ps(m[1], y, _mm512_fmadd_ps(m[2], z, m[3])));
}
inline __m512d fma3(const __m512d* m, __m512d x, __m512d y, __m512d z) {
    return _mm512_fmadd_pd(m[0], x, _mm512_fmadd_pd(m[1], y, _mm512_fmadd_pd(m[2], z, m[3])));
}

// ---- packed x,y,z: 16 floats / 8 doubles per vector, one block = 3 vectors ----------------

template <bool kStream, bool kNormalize>
void packedFloat(const Affine<float>& a, const float* in, float* out, std::size_t count) {
    const ShuffleF sh;
    __m512 m[12];
    for (int k = 0; k < 12; ++k) m[k] = _mm512_set1_ps(a.m[k]);
    std::size_t i = 0;
    if constexpr (kStream) {
        // packedAlignmentHead() >= 0 was checked by the caller.
        const auto head = static_cast<std::size_t>(packedAlignmentHead(out, 64));
        for (; i < std::min(head, count); ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
    }
    for (; i + 16 <= count; i += 16) {
        const float* p = in + 3 * i;
        const __m512 v0 = _mm512_loadu_ps(p), v1 = _mm512_loadu_ps(p + 16),
                     v2 = _mm512_loadu_ps(p + 32);
        __m512 xyz[3];
        for (int c = 0; c < 3; ++c) {
            const __m512 b = _mm512_mask_blend_ps(
                __mmask16(kF.from2[c]), _mm512_mask_blend_ps(__mmask16(kF.from1[c]), v0, v1), v2);
            xyz[c] = _mm512_permutexvar_ps(sh.g[c], b);
        }
        __m512 o[3];
        for (int r = 0; r < 3; ++r) o[r] = fma3(m + 4 * r, xyz[0], xyz[1], xyz[2]);
        if constexpr (kNormalize) {
            const __m512 len = _mm512_sqrt_ps(_mm512_fmadd_ps(
                o[2], o[2], _mm512_fmadd_ps(o[1], o[1], _mm512_mul_ps(o[0], o[0]))));
            for (int r = 0; r < 3; ++r) o[r] = _mm512_div_ps(o[r], len);
        }
        __m512 pc[3];
        for (int c = 0; c < 3; ++c) pc[c] = _mm512_permutexvar_ps(sh.s[c], o[c]);
        float* q = out + 3 * i;
        for (int k = 0; k < 3; ++k) {
            const __m512 w = _mm512_mask_blend_ps(
                __mmask16(kF.sel2[k]), _mm512_mask_blend_ps(__mmask16(kF.sel1[k]), pc[0], pc[1]),
                pc[2]);
            if constexpr (kStream)
                _mm512_stream_ps(q + 16 * k, w);
            else
                _mm512_storeu_ps(q + 16 * k, w);
        }
    }
    if constexpr (kStream) _mm_sfence();  // order the weakly-ordered stores before the release
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
}

template <bool kStream, bool kNormalize>
void packedDouble(const Affine<double>& a, const double* in, double* out, std::size_t count) {
    const ShuffleD sh;
    __m512d m[12];
    for (int k = 0; k < 12; ++k) m[k] = _mm512_set1_pd(a.m[k]);
    std::size_t i = 0;
    if constexpr (kStream) {
        const auto head = static_cast<std::size_t>(packedAlignmentHead(out, 64));
        for (; i < std::min(head, count); ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
    }
    for (; i + 8 <= count; i += 8) {
        const double* p = in + 3 * i;
        const __m512d v0 = _mm512_loadu_pd(p), v1 = _mm512_loadu_pd(p + 8),
                      v2 = _mm512_loadu_pd(p + 16);
        __m512d xyz[3];
        for (int c = 0; c < 3; ++c) {
            const __m512d b = _mm512_mask_blend_pd(
                __mmask8(kD.from2[c]), _mm512_mask_blend_pd(__mmask8(kD.from1[c]), v0, v1), v2);
            xyz[c] = _mm512_permutexvar_pd(sh.g[c], b);
        }
        __m512d o[3];
        for (int r = 0; r < 3; ++r) o[r] = fma3(m + 4 * r, xyz[0], xyz[1], xyz[2]);
        if constexpr (kNormalize) {
            const __m512d len = _mm512_sqrt_pd(_mm512_fmadd_pd(
                o[2], o[2], _mm512_fmadd_pd(o[1], o[1], _mm512_mul_pd(o[0], o[0]))));
            for (int r = 0; r < 3; ++r) o[r] = _mm512_div_pd(o[r], len);
        }
        __m512d pc[3];
        for (int c = 0; c < 3; ++c) pc[c] = _mm512_permutexvar_pd(sh.s[c], o[c]);
        double* q = out + 3 * i;
        for (int k = 0; k < 3; ++k) {
            const __m512d w = _mm512_mask_blend_pd(
                __mmask8(kD.sel2[k]), _mm512_mask_blend_pd(__mmask8(kD.sel1[k]), pc[0], pc[1]),
                pc[2]);
            if constexpr (kStream)
                _mm512_stream_pd(q + 8 * k, w);
            else
                _mm512_storeu_pd(q + 8 * k, w);
        }
    }
    if constexpr (kStream) _mm_sfence();
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
}

// ---- vec4 in and out: 4 floats / 2 doubles points per vector, w masked off -----------------
// Masked loads and stores never touch the w lanes, so the last point's w (outside the arrays,
// whose extent ends at its z) is never read or written.

template <bool kNormalize>
void vec4Float(const Affine<float>& a, const float* in, float* out, std::size_t count) {
    const __mmask16 xyz = 0x7777;
    const __m512 cx = _mm512_broadcast_f32x4(_mm_setr_ps(a.m[0], a.m[4], a.m[8], 0));
    const __m512 cy = _mm512_broadcast_f32x4(_mm_setr_ps(a.m[1], a.m[5], a.m[9], 0));
    const __m512 cz = _mm512_broadcast_f32x4(_mm_setr_ps(a.m[2], a.m[6], a.m[10], 0));
    const __m512 ct = _mm512_broadcast_f32x4(_mm_setr_ps(a.m[3], a.m[7], a.m[11], 0));
    std::size_t i = 0;
    for (; i + 4 <= count; i += 4) {
        const __m512 v = _mm512_maskz_loadu_ps(xyz, in + 4 * i);
        __m512 o =
            _mm512_fmadd_ps(cx, _mm512_permute_ps(v, 0x00),
                            _mm512_fmadd_ps(cy, _mm512_permute_ps(v, 0x55),
                                            _mm512_fmadd_ps(cz, _mm512_permute_ps(v, 0xAA), ct)));
        if constexpr (kNormalize) {
            const __m512 nx = _mm512_permute_ps(o, 0x00), ny = _mm512_permute_ps(o, 0x55),
                         nz = _mm512_permute_ps(o, 0xAA);
            const __m512 s =
                _mm512_fmadd_ps(nz, nz, _mm512_fmadd_ps(ny, ny, _mm512_mul_ps(nx, nx)));
            o = _mm512_div_ps(o, _mm512_sqrt_ps(s));
        }
        _mm512_mask_storeu_ps(out + 4 * i, xyz, o);
    }
    for (; i < count; ++i) transformOne(a, in + 4 * i, out + 4 * i, kNormalize);
}

template <bool kNormalize>
void vec4Double(const Affine<double>& a, const double* in, double* out, std::size_t count) {
    const __mmask8 xyz = 0x77;
    const __m512d cx = _mm512_setr_pd(a.m[0], a.m[4], a.m[8], 0, a.m[0], a.m[4], a.m[8], 0);
    const __m512d cy = _mm512_setr_pd(a.m[1], a.m[5], a.m[9], 0, a.m[1], a.m[5], a.m[9], 0);
    const __m512d cz = _mm512_setr_pd(a.m[2], a.m[6], a.m[10], 0, a.m[2], a.m[6], a.m[10], 0);
    const __m512d ct = _mm512_setr_pd(a.m[3], a.m[7], a.m[11], 0, a.m[3], a.m[7], a.m[11], 0);
    std::size_t i = 0;
    for (; i + 2 <= count; i += 2) {
        const __m512d v = _mm512_maskz_loadu_pd(xyz, in + 4 * i);
        __m512d o =
            _mm512_fmadd_pd(cx, _mm512_permutex_pd(v, 0x00),
                            _mm512_fmadd_pd(cy, _mm512_permutex_pd(v, 0x55),
                                            _mm512_fmadd_pd(cz, _mm512_permutex_pd(v, 0xAA), ct)));
        if constexpr (kNormalize) {
            const __m512d nx = _mm512_permutex_pd(o, 0x00), ny = _mm512_permutex_pd(o, 0x55),
                          nz = _mm512_permutex_pd(o, 0xAA);
            const __m512d s =
                _mm512_fmadd_pd(nz, nz, _mm512_fmadd_pd(ny, ny, _mm512_mul_pd(nx, nx)));
            o = _mm512_div_pd(o, _mm512_sqrt_pd(s));
        }
        _mm512_mask_storeu_pd(out + 4 * i, xyz, o);
    }
    for (; i < count; ++i) transformOne(a, in + 4 * i, out + 4 * i, kNormalize);
}

// ---- dispatch ------------------------------------------------------------------------------

// A streaming store writes this many bytes, so the packed output's streamed blocks start there.
constexpr std::size_t kStreamAlignment = 64;
#include "native_dispatch.inl"

}  // namespace
}  // namespace vqm::native::detail

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

#endif  // VQM_NATIVE_AVX512

namespace vqm::native::detail {

const Kernels* avx512Kernels() noexcept {
#if VQM_NATIVE_AVX512
    static constexpr Kernels k{&pointsKernel<float>, &pointsKernel<double>, &hierarchyKernel<float>,
                               &hierarchyKernel<double>};
    return &k;
#else
    return nullptr;
#endif
}

}  // namespace vqm::native::detail
