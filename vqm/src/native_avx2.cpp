// The AVX2 + FMA path (x86-64): 8 floats or 4 doubles per vector. Compiled with a target
// pragma, not a command-line flag, and only called after the CPU has been checked.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "native_kernels.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define VQM_NATIVE_AVX2 1
#include <immintrin.h>
#else
#define VQM_NATIVE_AVX2 0
#endif

#if VQM_NATIVE_AVX2

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif

namespace vqm::native::detail {
namespace {

// ---- transposes for the hierarchy: 8 transforms <-> 16 component vectors -----------------

using LaneFloat = __m256;
using LaneDouble = __m256d;

// 8x8 floats: out[c] lane r = in[r] lane c.
inline void transpose8(const __m256* r, __m256* out) {
    __m256 t[8], u[8];
    for (int i = 0; i < 4; ++i) {
        t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    for (int i = 0; i < 2; ++i) {
        u[4 * i + 0] = _mm256_shuffle_ps(t[4 * i + 0], t[4 * i + 2], 0x44);
        u[4 * i + 1] = _mm256_shuffle_ps(t[4 * i + 0], t[4 * i + 2], 0xEE);
        u[4 * i + 2] = _mm256_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0x44);
        u[4 * i + 3] = _mm256_shuffle_ps(t[4 * i + 1], t[4 * i + 3], 0xEE);
    }
    for (int j = 0; j < 4; ++j) {
        out[j] = _mm256_permute2f128_ps(u[j], u[4 + j], 0x20);
        out[4 + j] = _mm256_permute2f128_ps(u[j], u[4 + j], 0x31);
    }
}

// 4x4 doubles.
inline void transpose4(const __m256d* r, __m256d* out) {
    const __m256d t0 = _mm256_unpacklo_pd(r[0], r[1]), t1 = _mm256_unpackhi_pd(r[0], r[1]);
    const __m256d t2 = _mm256_unpacklo_pd(r[2], r[3]), t3 = _mm256_unpackhi_pd(r[2], r[3]);
    out[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
    out[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
    out[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
    out[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

inline void transposeIn(__m256 (&c)[16], const float* first, std::size_t stride, int n) {
    __m256 lo[8], hi[8];
    for (int l = 0; l < 8; ++l) {
        const float* p = first + static_cast<std::size_t>(l < n ? l : 0) * stride;
        lo[l] = _mm256_loadu_ps(p);
        hi[l] = _mm256_loadu_ps(p + 8);
    }
    transpose8(lo, c);
    transpose8(hi, c + 8);
}
inline void transposeOut(const __m256 (&c)[16], float* first, std::size_t stride, int n) {
    __m256 lo[8], hi[8];
    transpose8(c, lo);
    transpose8(c + 8, hi);
    for (int l = 0; l < n; ++l) {
        float* p = first + static_cast<std::size_t>(l) * stride;
        _mm256_storeu_ps(p, lo[l]);
        _mm256_storeu_ps(p + 8, hi[l]);
    }
}
inline void transposeIn(__m256d (&c)[16], const double* first, std::size_t stride, int n) {
    __m256d r[4][4];  // r[quarter][lane]
    for (int l = 0; l < 4; ++l) {
        const double* p = first + static_cast<std::size_t>(l < n ? l : 0) * stride;
        for (int q = 0; q < 4; ++q) r[q][l] = _mm256_loadu_pd(p + 4 * q);
    }
    for (int q = 0; q < 4; ++q) transpose4(r[q], c + 4 * q);
}
inline void transposeOut(const __m256d (&c)[16], double* first, std::size_t stride, int n) {
    __m256d r[4][4];
    for (int q = 0; q < 4; ++q) transpose4(c + 4 * q, r[q]);
    for (int l = 0; l < n; ++l) {
        double* p = first + static_cast<std::size_t>(l) * stride;
        for (int q = 0; q < 4; ++q) _mm256_storeu_pd(p + 4 * q, r[q][l]);
    }
}

#define VQM_NATIVE_VECTOR_BYTES 32
#define VQM_NATIVE_FMA 1
#define VQM_NATIVE_TRANSPOSE 1
#include "native_generic.inl"
#undef VQM_NATIVE_TRANSPOSE
#undef VQM_NATIVE_FMA
#undef VQM_NATIVE_VECTOR_BYTES

constexpr Interleave<8> kF = makeInterleave<8>();  // floats
constexpr Interleave<4> kD = makeInterleave<4>();  // doubles

inline __m256i lanes8(const std::array<int, 8>& idx) {
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(idx.data()));
}

// ---- float, packed x,y,z: 8 points = 3 vectors --------------------------------------------

template <int C>
inline __m256 gatherF(__m256 v0, __m256 v1, __m256 v2, __m256i idx) {
    // Immediates through constexpr variables: at -O0 GCC's intrinsics are macros that need them.
    constexpr int m1 = static_cast<int>(kF.from1[C]), m2 = static_cast<int>(kF.from2[C]);
    const __m256 m = _mm256_blend_ps(_mm256_blend_ps(v0, v1, m1), v2, m2);
    return _mm256_permutevar8x32_ps(m, idx);
}
template <int K>
inline __m256 interleaveF(__m256 px, __m256 py, __m256 pz) {
    constexpr int m1 = static_cast<int>(kF.sel1[K]), m2 = static_cast<int>(kF.sel2[K]);
    return _mm256_blend_ps(_mm256_blend_ps(px, py, m1), pz, m2);
}

template <bool kStream, bool kNormalize>
void packedFloat(const Affine<float>& a, const float* in, float* out, std::size_t count) {
    const __m256i g0 = lanes8(kF.gather[0]), g1 = lanes8(kF.gather[1]), g2 = lanes8(kF.gather[2]);
    const __m256i s0 = lanes8(kF.scatter[0]), s1 = lanes8(kF.scatter[1]),
                  s2 = lanes8(kF.scatter[2]);
    __m256 m[12];
    for (int k = 0; k < 12; ++k) m[k] = _mm256_set1_ps(a.m[k]);
    std::size_t i = 0;
    if constexpr (kStream) {
        // packedAlignmentHead() >= 0 was checked by the caller.
        const auto head = static_cast<std::size_t>(packedAlignmentHead(out, 32));
        for (; i < std::min(head, count); ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
    }
    for (; i + 8 <= count; i += 8) {
        const float* p = in + 3 * i;
        const __m256 v0 = _mm256_loadu_ps(p), v1 = _mm256_loadu_ps(p + 8),
                     v2 = _mm256_loadu_ps(p + 16);
        const __m256 x = gatherF<0>(v0, v1, v2, g0);
        const __m256 y = gatherF<1>(v0, v1, v2, g1);
        const __m256 z = gatherF<2>(v0, v1, v2, g2);
        __m256 ox =
            _mm256_fmadd_ps(m[0], x, _mm256_fmadd_ps(m[1], y, _mm256_fmadd_ps(m[2], z, m[3])));
        __m256 oy =
            _mm256_fmadd_ps(m[4], x, _mm256_fmadd_ps(m[5], y, _mm256_fmadd_ps(m[6], z, m[7])));
        __m256 oz =
            _mm256_fmadd_ps(m[8], x, _mm256_fmadd_ps(m[9], y, _mm256_fmadd_ps(m[10], z, m[11])));
        if constexpr (kNormalize) {
            const __m256 len = _mm256_sqrt_ps(
                _mm256_fmadd_ps(oz, oz, _mm256_fmadd_ps(oy, oy, _mm256_mul_ps(ox, ox))));
            ox = _mm256_div_ps(ox, len);
            oy = _mm256_div_ps(oy, len);
            oz = _mm256_div_ps(oz, len);
        }
        const __m256 px = _mm256_permutevar8x32_ps(ox, s0);
        const __m256 py = _mm256_permutevar8x32_ps(oy, s1);
        const __m256 pz = _mm256_permutevar8x32_ps(oz, s2);
        float* o = out + 3 * i;
        if constexpr (kStream) {
            _mm256_stream_ps(o, interleaveF<0>(px, py, pz));
            _mm256_stream_ps(o + 8, interleaveF<1>(px, py, pz));
            _mm256_stream_ps(o + 16, interleaveF<2>(px, py, pz));
        } else {
            _mm256_storeu_ps(o, interleaveF<0>(px, py, pz));
            _mm256_storeu_ps(o + 8, interleaveF<1>(px, py, pz));
            _mm256_storeu_ps(o + 16, interleaveF<2>(px, py, pz));
        }
    }
    if constexpr (kStream) _mm_sfence();  // order the weakly-ordered stores before the release
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
}

// ---- float, vec4 in and out: 2 points per vector, w left as it was -------------------------

template <bool kNormalize>
void vec4Float(const Affine<float>& a, const float* in, float* out, std::size_t count) {
    const __m256 cx = _mm256_setr_ps(a.m[0], a.m[4], a.m[8], 0, a.m[0], a.m[4], a.m[8], 0);
    const __m256 cy = _mm256_setr_ps(a.m[1], a.m[5], a.m[9], 0, a.m[1], a.m[5], a.m[9], 0);
    const __m256 cz = _mm256_setr_ps(a.m[2], a.m[6], a.m[10], 0, a.m[2], a.m[6], a.m[10], 0);
    const __m256 ct = _mm256_setr_ps(a.m[3], a.m[7], a.m[11], 0, a.m[3], a.m[7], a.m[11], 0);
    std::size_t i = 0;
    // The w of the last point lies outside the arrays (their extent ends at its z), so the
    // vector loop stops one point early.
    for (; i + 2 < count; i += 2) {
        const __m256 v = _mm256_loadu_ps(in + 4 * i);
        __m256 o =
            _mm256_fmadd_ps(cx, _mm256_permute_ps(v, 0x00),
                            _mm256_fmadd_ps(cy, _mm256_permute_ps(v, 0x55),
                                            _mm256_fmadd_ps(cz, _mm256_permute_ps(v, 0xAA), ct)));
        if constexpr (kNormalize) {
            const __m256 nx = _mm256_permute_ps(o, 0x00), ny = _mm256_permute_ps(o, 0x55),
                         nz = _mm256_permute_ps(o, 0xAA);
            const __m256 s =
                _mm256_fmadd_ps(nz, nz, _mm256_fmadd_ps(ny, ny, _mm256_mul_ps(nx, nx)));
            o = _mm256_div_ps(o, _mm256_sqrt_ps(s));
        }
        const __m256 w = in == out ? v : _mm256_loadu_ps(out + 4 * i);
        _mm256_storeu_ps(out + 4 * i, _mm256_blend_ps(o, w, 0x88));
    }
    for (; i < count; ++i) transformOne(a, in + 4 * i, out + 4 * i, kNormalize);
}

// ---- double, packed x,y,z: 4 points = 3 vectors -------------------------------------------

template <int C>
inline __m256d gatherD(__m256d v0, __m256d v1, __m256d v2) {
    constexpr int m1 = static_cast<int>(kD.from1[C]), m2 = static_cast<int>(kD.from2[C]);
    constexpr int g = permuteImm4(kD.gather[C]);
    const __m256d m = _mm256_blend_pd(_mm256_blend_pd(v0, v1, m1), v2, m2);
    return _mm256_permute4x64_pd(m, g);
}
template <int C>
inline __m256d scatterD(__m256d v) {
    constexpr int s = permuteImm4(kD.scatter[C]);
    return _mm256_permute4x64_pd(v, s);
}
template <int K>
inline __m256d interleaveD(__m256d px, __m256d py, __m256d pz) {
    constexpr int m1 = static_cast<int>(kD.sel1[K]), m2 = static_cast<int>(kD.sel2[K]);
    return _mm256_blend_pd(_mm256_blend_pd(px, py, m1), pz, m2);
}

template <bool kStream, bool kNormalize>
void packedDouble(const Affine<double>& a, const double* in, double* out, std::size_t count) {
    __m256d m[12];
    for (int k = 0; k < 12; ++k) m[k] = _mm256_set1_pd(a.m[k]);
    std::size_t i = 0;
    if constexpr (kStream) {
        const auto head = static_cast<std::size_t>(packedAlignmentHead(out, 32));
        for (; i < std::min(head, count); ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
    }
    for (; i + 4 <= count; i += 4) {
        const double* p = in + 3 * i;
        const __m256d v0 = _mm256_loadu_pd(p), v1 = _mm256_loadu_pd(p + 4),
                      v2 = _mm256_loadu_pd(p + 8);
        const __m256d x = gatherD<0>(v0, v1, v2);
        const __m256d y = gatherD<1>(v0, v1, v2);
        const __m256d z = gatherD<2>(v0, v1, v2);
        __m256d ox =
            _mm256_fmadd_pd(m[0], x, _mm256_fmadd_pd(m[1], y, _mm256_fmadd_pd(m[2], z, m[3])));
        __m256d oy =
            _mm256_fmadd_pd(m[4], x, _mm256_fmadd_pd(m[5], y, _mm256_fmadd_pd(m[6], z, m[7])));
        __m256d oz =
            _mm256_fmadd_pd(m[8], x, _mm256_fmadd_pd(m[9], y, _mm256_fmadd_pd(m[10], z, m[11])));
        if constexpr (kNormalize) {
            const __m256d len = _mm256_sqrt_pd(
                _mm256_fmadd_pd(oz, oz, _mm256_fmadd_pd(oy, oy, _mm256_mul_pd(ox, ox))));
            ox = _mm256_div_pd(ox, len);
            oy = _mm256_div_pd(oy, len);
            oz = _mm256_div_pd(oz, len);
        }
        const __m256d px = scatterD<0>(ox), py = scatterD<1>(oy), pz = scatterD<2>(oz);
        double* o = out + 3 * i;
        if constexpr (kStream) {
            _mm256_stream_pd(o, interleaveD<0>(px, py, pz));
            _mm256_stream_pd(o + 4, interleaveD<1>(px, py, pz));
            _mm256_stream_pd(o + 8, interleaveD<2>(px, py, pz));
        } else {
            _mm256_storeu_pd(o, interleaveD<0>(px, py, pz));
            _mm256_storeu_pd(o + 4, interleaveD<1>(px, py, pz));
            _mm256_storeu_pd(o + 8, interleaveD<2>(px, py, pz));
        }
    }
    if constexpr (kStream) _mm_sfence();
    for (; i < count; ++i) transformOne(a, in + 3 * i, out + 3 * i, kNormalize);
}

// ---- double, vec4 in and out: 1 point per vector ------------------------------------------

template <bool kNormalize>
void vec4Double(const Affine<double>& a, const double* in, double* out, std::size_t count) {
    const __m256d cx = _mm256_setr_pd(a.m[0], a.m[4], a.m[8], 0);
    const __m256d cy = _mm256_setr_pd(a.m[1], a.m[5], a.m[9], 0);
    const __m256d cz = _mm256_setr_pd(a.m[2], a.m[6], a.m[10], 0);
    const __m256d ct = _mm256_setr_pd(a.m[3], a.m[7], a.m[11], 0);
    std::size_t i = 0;
    for (; i + 1 < count; ++i) {  // the last point's w is outside the arrays
        const __m256d v = _mm256_loadu_pd(in + 4 * i);
        __m256d o = _mm256_fmadd_pd(
            cx, _mm256_permute4x64_pd(v, 0x00),
            _mm256_fmadd_pd(cy, _mm256_permute4x64_pd(v, 0x55),
                            _mm256_fmadd_pd(cz, _mm256_permute4x64_pd(v, 0xAA), ct)));
        if constexpr (kNormalize) {
            const __m256d nx = _mm256_permute4x64_pd(o, 0x00), ny = _mm256_permute4x64_pd(o, 0x55),
                          nz = _mm256_permute4x64_pd(o, 0xAA);
            const __m256d s =
                _mm256_fmadd_pd(nz, nz, _mm256_fmadd_pd(ny, ny, _mm256_mul_pd(nx, nx)));
            o = _mm256_div_pd(o, _mm256_sqrt_pd(s));
        }
        const __m256d w = in == out ? v : _mm256_loadu_pd(out + 4 * i);
        _mm256_storeu_pd(out + 4 * i, _mm256_blend_pd(o, w, 0x8));
    }
    for (; i < count; ++i) transformOne(a, in + 4 * i, out + 4 * i, kNormalize);
}

// ---- dispatch ------------------------------------------------------------------------------

// A streaming store writes this many bytes, so the packed output's streamed blocks start there.
constexpr std::size_t kStreamAlignment = 32;
#include "native_dispatch.inl"

}  // namespace
}  // namespace vqm::native::detail

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

#endif  // VQM_NATIVE_AVX2

namespace vqm::native::detail {

const Kernels* avx2Kernels() noexcept {
#if VQM_NATIVE_AVX2
    static constexpr Kernels k{&pointsKernel<float>, &pointsKernel<double>, &hierarchyKernel<float>,
                               &hierarchyKernel<double>};
    return &k;
#else
    return nullptr;
#endif
}

}  // namespace vqm::native::detail
