// The points dispatch shared by the SIMD kernel files (native_avx2.cpp, native_avx512.cpp):
// included textually after a file's kernels, inside its namespace and its target region, so that
// each file compiles its own copy against its own kernels (no call crosses instruction sets and
// nothing inlined changes). It names that file's packedFloat / packedDouble<kStream,
// kNormalize>, vec4Float / vec4Double<kNormalize>, stridedKernel, and kStreamAlignment (the
// bytes of one streaming store).

template <typename T>
void pointsKernel(const Affine<T>& a, const T* in, std::size_t is, T* out, std::size_t os,
                  std::size_t count, bool normalize, bool stream) noexcept {
    if (is == 3 && os == 3) {
        stream = stream && packedAlignmentHead(out, kStreamAlignment) >= 0;
        if constexpr (sizeof(T) == sizeof(float)) {
            if (stream)
                normalize ? packedFloat<true, true>(a, in, out, count)
                          : packedFloat<true, false>(a, in, out, count);
            else
                normalize ? packedFloat<false, true>(a, in, out, count)
                          : packedFloat<false, false>(a, in, out, count);
        } else {
            if (stream)
                normalize ? packedDouble<true, true>(a, in, out, count)
                          : packedDouble<true, false>(a, in, out, count);
            else
                normalize ? packedDouble<false, true>(a, in, out, count)
                          : packedDouble<false, false>(a, in, out, count);
        }
    } else if (is == 4 && os == 4) {
        if constexpr (sizeof(T) == sizeof(float))
            normalize ? vec4Float<true>(a, in, out, count) : vec4Float<false>(a, in, out, count);
        else
            normalize ? vec4Double<true>(a, in, out, count) : vec4Double<false>(a, in, out, count);
    } else {
        stridedKernel(a, in, is, out, os, count, normalize);
    }
}
