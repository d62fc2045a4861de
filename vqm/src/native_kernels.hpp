// Private to vqm_core: the kernel table that each instruction-set path fills in, and the
// helpers shared by the kernel sources. Not installed.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "vqm/vqm.hpp"

namespace vqm::native::detail {

// The affine 3x4 [R M | v] by rows: output coordinate r = m[4r] x + m[4r+1] y + m[4r+2] z +
// m[4r+3].
template <typename T>
struct Affine {
    alignas(64) T m[12] = {};
};

// count points from in (stride inStride elements) to out (stride outStride); in == out allowed
// when the strides are equal. normalize: divide each result by its length (normals, whose
// Affine has a zero translation column). stream: use non-temporal stores where the layout
// allows (packed output); the kernel ends with a store fence when it used them.
template <typename T>
using PointKernel = void (*)(const Affine<T>& a, const T* in, std::size_t inStride, T* out,
                             std::size_t outStride, std::size_t count, bool normalize,
                             bool stream) noexcept;

// Local to model for `instances` consecutive instances of one hierarchy, starting at locals and
// models (already offset to the first instance). order: parents before children. packedLayout:
// BasicVQM<T> is laid out as namespace layout says, so transforms may be loaded whole.
template <typename T>
using HierarchyKernel = void (*)(const std::int32_t* parents, const std::uint32_t* order,
                                 std::size_t joints, const BasicVQM<T>* locals, BasicVQM<T>* models,
                                 std::size_t instances, bool packedLayout) noexcept;

struct Kernels {
    PointKernel<float> pointsFloat = nullptr;
    PointKernel<double> pointsDouble = nullptr;
    HierarchyKernel<float> hierarchyFloat = nullptr;
    HierarchyKernel<double> hierarchyDouble = nullptr;

    template <typename T>
    PointKernel<T> points() const {
        return ofWidth<T>(pointsFloat, pointsDouble);
    }
    template <typename T>
    HierarchyKernel<T> hierarchy() const {
        return ofWidth<T>(hierarchyFloat, hierarchyDouble);
    }

  private:
    // The float or the double one of a pair of kernels, by the scalar T.
    template <typename T, typename F, typename D>
    static auto ofWidth(F forFloat, D forDouble) {
        if constexpr (sizeof(T) == sizeof(float))
            return forFloat;
        else
            return forDouble;
    }
};

// Always present.
const Kernels& portableKernels() noexcept;
// Null when the path was not compiled into this build (non-x86-64, or a compiler without the
// target attribute); the caller checks the CPU before using a non-null table.
const Kernels* avx2Kernels() noexcept;
const Kernels* avx512Kernels() noexcept;

// Where each component of a BasicVQM<T> sits in its memory when it is 16 packed T: v.x, v.y, v.z,
// then q in GLM's storage order (x, y, z, w unless GLM_FORCE_QUAT_DATA_WXYZ), then M column by
// column. The hierarchy kernels of the SIMD paths load whole transforms with vector loads and
// transpose them; native.cpp checks this layout at run time (layoutMatches) and otherwise has
// them read through the accessors.
namespace layout {
inline constexpr int kV = 0;
#if defined(GLM_FORCE_QUAT_DATA_WXYZ)
inline constexpr int kQW = 3, kQX = 4, kQY = 5, kQZ = 6;
#else
inline constexpr int kQX = 3, kQY = 4, kQZ = 5, kQW = 6;
#endif
inline constexpr int kM = 7;  // M[c][r] at kM + 3 c + r
}  // namespace layout

// Lane tables for deinterleaving packed x,y,z with vectors of W lanes, W not a multiple of 3.
// A block of W points is 3 vectors (elements 0..3W-1). Element e = 3p + c (point p, component
// c) sits in vector e / W, lane e % W. Because 3 is invertible modulo W, for a fixed c the lanes
// (3p + c) % W are all different: one blend of the three vectors per component puts every
// point's c in its own lane, and one permute sorts the lanes by point. Interleaving runs the
// same steps backwards.
template <int W>
struct Interleave {
    static_assert(W % 3 != 0);
    std::array<std::array<int, W>, 3> gather{};   // gather[c][p]: blended lane holding c of point p
    std::array<std::array<int, W>, 3> scatter{};  // scatter[c][l]: point whose c goes to lane l
    std::array<unsigned, 3> from1{};  // bit l: lane l of component c's blend comes from vector 1
    std::array<unsigned, 3> from2{};  // ... from vector 2
    std::array<unsigned, 3> sel1{};   // bit l: lane l of output vector k holds component 1
    std::array<unsigned, 3> sel2{};   // ... component 2
};

template <int W>
constexpr Interleave<W> makeInterleave() {
    Interleave<W> t{};
    for (int c = 0; c < 3; ++c) {
        for (int p = 0; p < W; ++p) {
            const int e = 3 * p + c;
            const int k = e / W;
            const int l = e % W;
            t.gather[c][p] = l;
            t.scatter[c][l] = p;
            if (k == 1) t.from1[c] |= 1u << l;
            if (k == 2) t.from2[c] |= 1u << l;
        }
    }
    for (int k = 0; k < 3; ++k) {
        for (int l = 0; l < W; ++l) {
            const int c = (k * W + l) % 3;
            if (c == 1) t.sel1[k] |= 1u << l;
            if (c == 2) t.sel2[k] |= 1u << l;
        }
    }
    return t;
}

// Immediate for a 4-lane permute (vpermpd / vpermilps): lane i takes source lane idx[i].
constexpr int permuteImm4(const std::array<int, 4>& idx) {
    return idx[0] | (idx[1] << 2) | (idx[2] << 4) | (idx[3] << 6);
}

// The first point index h in [0, lanes) at which out + 3h is aligned to `bytes`, or -1 when
// none is (out not aligned to its element size). For streaming stores of packed x,y,z.
template <typename T>
int packedAlignmentHead(const T* out, std::size_t bytes) {
    const auto base = reinterpret_cast<std::uintptr_t>(out);
    const int lanes = static_cast<int>(bytes / sizeof(T));
    for (int h = 0; h < lanes; ++h)
        if ((base + 3 * static_cast<std::uintptr_t>(h) * sizeof(T)) % bytes == 0) return h;
    return -1;
}

}  // namespace vqm::native::detail
