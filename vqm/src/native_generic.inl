// The kernels written once in plain C++ and compiled once per instruction-set path: each
// native_<path>.cpp includes this file inside its own namespace, after the target pragma, so
// the compiler vectorises the same loops for SSE2, AVX2 or AVX-512. Everything here has
// internal linkage (the including namespace is anonymous), and every header it needs is
// included before the pragma, so no inline function of a shared header is ever compiled
// with a wider target than the baseline (which could otherwise leak through the linker's
// choice between identical weak copies).
//
// Expects: VQM_NATIVE_VECTOR_BYTES (16, 32 or 64) and VQM_NATIVE_FMA (0 or 1), and
// native_kernels.hpp / vqm.hpp included.

// a * b + c, fused where the path has FMA. The scalar code spells out the same fused chain as
// the vector kernels, so a point gives the same bits whether it falls in a vector block or in
// a head or tail: results do not depend on the thread count or on the alignment of a chunk.
template <typename T>
inline T madd(T a, T b, T c) {
#if VQM_NATIVE_FMA
    return std::fma(a, b, c);
#else
    return a * b + c;
#endif
}

// One point: a0 x + (a1 y + (a2 z + a3)), as the vector kernels.
template <typename T>
inline void transformOne(const Affine<T>& a, const T* p, T* o, bool normalize) {
    const T x = p[0], y = p[1], z = p[2];
    T ox = madd(a.m[0], x, madd(a.m[1], y, madd(a.m[2], z, a.m[3])));
    T oy = madd(a.m[4], x, madd(a.m[5], y, madd(a.m[6], z, a.m[7])));
    T oz = madd(a.m[8], x, madd(a.m[9], y, madd(a.m[10], z, a.m[11])));
    if (normalize) {
        // As the reference: n / length(n); a zero normal becomes NaN.
        const T len = std::sqrt(madd(oz, oz, madd(oy, oy, ox * ox)));
        ox /= len;
        oy /= len;
        oz /= len;
    }
    o[0] = ox;
    o[1] = oy;
    o[2] = oz;
}

// B points through structure-of-arrays temporaries: the gather and scatter loops are strided,
// the arithmetic in between is straight vector code. All loads happen before any store, so
// in == out (same stride) is safe.
template <typename T, int B>
inline void blockSoA(const Affine<T>& a, const T* in, std::size_t is, T* out, std::size_t os,
                     bool normalize) {
    T x[B], y[B], z[B];
    for (int l = 0; l < B; ++l) {
        x[l] = in[l * is];
        y[l] = in[l * is + 1];
        z[l] = in[l * is + 2];
    }
    T ox[B], oy[B], oz[B];
    for (int l = 0; l < B; ++l) {
        ox[l] = madd(a.m[0], x[l], madd(a.m[1], y[l], madd(a.m[2], z[l], a.m[3])));
        oy[l] = madd(a.m[4], x[l], madd(a.m[5], y[l], madd(a.m[6], z[l], a.m[7])));
        oz[l] = madd(a.m[8], x[l], madd(a.m[9], y[l], madd(a.m[10], z[l], a.m[11])));
    }
    if (normalize) {
        for (int l = 0; l < B; ++l) {
            const T len = std::sqrt(madd(oz[l], oz[l], madd(oy[l], oy[l], ox[l] * ox[l])));
            ox[l] /= len;
            oy[l] /= len;
            oz[l] /= len;
        }
    }
    for (int l = 0; l < B; ++l) {
        out[l * os] = ox[l];
        out[l * os + 1] = oy[l];
        out[l * os + 2] = oz[l];
    }
}

// Any strides (>= 3).
template <typename T>
void stridedKernel(const Affine<T>& a, const T* in, std::size_t is, T* out, std::size_t os,
                   std::size_t count, bool normalize) {
    constexpr int B = 2 * VQM_NATIVE_VECTOR_BYTES / int(sizeof(T));
    std::size_t i = 0;
    for (; i + B <= count; i += B) blockSoA<T, B>(a, in + i * is, is, out + i * os, os, normalize);
    for (; i < count; ++i) transformOne(a, in + i * is, out + i * os, normalize);
}

// ---------------------------------------------------------------------------------------------
// Hierarchies: L instances side by side, one per lane, in structure-of-arrays form. The
// arithmetic is vqm::compose() (and GLM's quaternion and matrix products inside it) written
// out term by term in the same order, so that the only differences from the reference are
// fused multiply-adds where the target has them.
//
// The lanes are GCC/Clang vector types rather than arrays in a loop, so the code is vector code
// at any optimisation level: at -O2 (RelWithDebInfo) GCC 12's cheap cost model leaves a loop
// over lanes scalar.

// A path with transposes (VQM_NATIVE_TRANSPOSE) names its own lane types, the intrinsics' vector
// types, and defines transposeIn / transposeOut for them (16 components of up to L transforms,
// `stride` elements apart, to and from one vector per component; lanes at or beyond n read
// transform 0 and are never written).
#if !VQM_NATIVE_TRANSPOSE
typedef float LaneFloat __attribute__((vector_size(VQM_NATIVE_VECTOR_BYTES)));
typedef double LaneDouble __attribute__((vector_size(VQM_NATIVE_VECTOR_BYTES)));
#endif

template <typename T>
struct LaneOf {
    using type = LaneFloat;
};
template <>
struct LaneOf<double> {
    using type = LaneDouble;
};

template <typename T>
struct LanesVQM {
    using V = typename LaneOf<T>::type;
    static constexpr int L = VQM_NATIVE_VECTOR_BYTES / int(sizeof(T));
    V v[3];
    V q[4];  // w, x, y, z
    V M[9];  // column-major: M[3 * column + row]
};

// Lanes at or beyond n repeat lane 0 so that the arithmetic stays finite; they are never stored.
template <typename T>
inline void loadLanes(LanesVQM<T>& s, const BasicVQM<T>* base, std::size_t stride, int n,
                      bool packedLayout) {
#if VQM_NATIVE_TRANSPOSE
    if (packedLayout) {
        typename LanesVQM<T>::V c[16];
        transposeIn(c, reinterpret_cast<const T*>(base), 16 * stride, n);
        for (int k = 0; k < 3; ++k) s.v[k] = c[layout::kV + k];
        s.q[0] = c[layout::kQW];
        s.q[1] = c[layout::kQX];
        s.q[2] = c[layout::kQY];
        s.q[3] = c[layout::kQZ];
        for (int k = 0; k < 9; ++k) s.M[k] = c[layout::kM + k];
        return;
    }
#else
    (void)packedLayout;
#endif
    for (int l = 0; l < LanesVQM<T>::L; ++l) {
        const BasicVQM<T>& t = base[static_cast<std::size_t>(l < n ? l : 0) * stride];
        const Vec3<T>& v = t.v();
        const Quat<T>& q = t.q();
        const Mat3<T>& M = t.M();
        s.v[0][l] = v.x;
        s.v[1][l] = v.y;
        s.v[2][l] = v.z;
        s.q[0][l] = q.w;
        s.q[1][l] = q.x;
        s.q[2][l] = q.y;
        s.q[3][l] = q.z;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) s.M[3 * c + r][l] = M[c][r];
    }
}

template <typename T>
inline void storeLanes(const LanesVQM<T>& s, BasicVQM<T>* base, std::size_t stride, int n,
                       bool packedLayout) {
#if VQM_NATIVE_TRANSPOSE
    if (packedLayout) {
        typename LanesVQM<T>::V c[16];
        for (int k = 0; k < 3; ++k) c[layout::kV + k] = s.v[k];
        c[layout::kQW] = s.q[0];
        c[layout::kQX] = s.q[1];
        c[layout::kQY] = s.q[2];
        c[layout::kQZ] = s.q[3];
        for (int k = 0; k < 9; ++k) c[layout::kM + k] = s.M[k];
        transposeOut(c, reinterpret_cast<T*>(base), 16 * stride, n);
        return;
    }
#else
    (void)packedLayout;
#endif
    for (int l = 0; l < n; ++l) {
        const Mat3<T> M(s.M[0][l], s.M[1][l], s.M[2][l], s.M[3][l], s.M[4][l], s.M[5][l], s.M[6][l],
                        s.M[7][l], s.M[8][l]);
        base[static_cast<std::size_t>(l) * stride] =
            BasicVQM<T>(typename BasicVQM<T>::Unchecked{}, Vec3<T>(s.v[0][l], s.v[1][l], s.v[2][l]),
                        quatWXYZ(s.q[0][l], s.q[1][l], s.q[2][l], s.q[3][l]), M);
    }
}

// o = parent o child, lane by lane (MATH.md 3.5).
template <typename T>
inline void composeLanes(const LanesVQM<T>& P, const LanesVQM<T>& C, LanesVQM<T>& o) {
    using V = typename LanesVQM<T>::V;
    const V pw = P.q[0], px = P.q[1], py = P.q[2], pz = P.q[3];
    const V cw = C.q[0], cx = C.q[1], cy = C.q[2], cz = C.q[3];

    // v = parent.q * (parent.M * child.v) + parent.v  (GLM: v + ((u x v) w + u x (u x v)) 2)
    const V cvx = C.v[0], cvy = C.v[1], cvz = C.v[2];
    const V mx = P.M[0] * cvx + P.M[3] * cvy + P.M[6] * cvz;
    const V my = P.M[1] * cvx + P.M[4] * cvy + P.M[7] * cvz;
    const V mz = P.M[2] * cvx + P.M[5] * cvy + P.M[8] * cvz;
    const V uvx = py * mz - my * pz;
    const V uvy = pz * mx - mz * px;
    const V uvz = px * my - mx * py;
    const V uuvx = py * uvz - uvy * pz;
    const V uuvy = pz * uvx - uvz * px;
    const V uuvz = px * uvy - uvx * py;
    o.v[0] = (mx + ((uvx * pw) + uuvx) * T(2)) + P.v[0];
    o.v[1] = (my + ((uvy * pw) + uuvy) * T(2)) + P.v[1];
    o.v[2] = (mz + ((uvz * pw) + uuvz) * T(2)) + P.v[2];

    // q = normalize(parent.q * child.q)
    const V qw = pw * cw - px * cx - py * cy - pz * cz;
    const V qx = pw * cx + px * cw + py * cz - pz * cy;
    const V qy = pw * cy + py * cw + pz * cx - px * cz;
    const V qz = pw * cz + pz * cw + px * cy - py * cx;
    V len = (qw * qw + qx * qx) + (qy * qy + qz * qz);
    // std::sqrt per lane: the vector extensions have no square root, and the compiler turns
    // these into one scalar instruction each.
    for (int l = 0; l < LanesVQM<T>::L; ++l) len[l] = std::sqrt(len[l]);
    const V inv = T(1) / len;
    const auto ok = !(len <= T(0));  // GLM: the identity for a zero length, NaN passes
    const V zero = {}, one = zero + T(1);
    o.q[0] = ok ? qw * inv : one;
    o.q[1] = ok ? qx * inv : zero;
    o.q[2] = ok ? qy * inv : zero;
    o.q[3] = ok ? qz * inv : zero;

    // Rc = mat3_cast(child.q), column-major R[3 * column + row]
    const V qxx = cx * cx, qyy = cy * cy, qzz = cz * cz;
    const V qxz = cx * cz, qxy = cx * cy, qyz = cy * cz;
    const V qwx = cw * cx, qwy = cw * cy, qwz = cw * cz;
    V R[9];
    R[0] = T(1) - T(2) * (qyy + qzz);
    R[1] = T(2) * (qxy + qwz);
    R[2] = T(2) * (qxz - qwy);
    R[3] = T(2) * (qxy - qwz);
    R[4] = T(1) - T(2) * (qxx + qzz);
    R[5] = T(2) * (qyz + qwx);
    R[6] = T(2) * (qxz + qwy);
    R[7] = T(2) * (qyz - qwx);
    R[8] = T(1) - T(2) * (qxx + qyy);

    // M = transpose(Rc) * (parent.M * (Rc * child.M)); (A B)[c][r] = sum_k A[k][r] B[c][k]
    V A[9], B[9];
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            A[3 * c + r] =
                R[r] * C.M[3 * c] + R[3 + r] * C.M[3 * c + 1] + R[6 + r] * C.M[3 * c + 2];
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            B[3 * c + r] =
                P.M[r] * A[3 * c] + P.M[3 + r] * A[3 * c + 1] + P.M[6 + r] * A[3 * c + 2];
    // transpose(Rc)[k][r] = Rc[r][k] = R[3 * r + k]
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            o.M[3 * c + r] =
                R[3 * r] * B[3 * c] + R[3 * r + 1] * B[3 * c + 1] + R[3 * r + 2] * B[3 * c + 2];
}

// Asks for the cache lines of bytes [from, to) of p.
inline void prefetchRange(const void* p, std::size_t from, std::size_t to, bool forWrite) {
    const char* c = static_cast<const char*>(p);
    for (std::size_t o = from & ~std::size_t(63); o < to; o += 64) {
        if (forWrite)
            __builtin_prefetch(c + o, 1, 3);
        else
            __builtin_prefetch(c + o, 0, 3);
    }
}

// n <= L instances starting at locals / models, each `joints` transforms apart. The lanes read
// one transform from each of n instances, `joints` transforms apart, in the order of the levels:
// an access pattern no hardware prefetcher follows. So while one group is composed, the next
// group's `nextCount` transforms (contiguous after this group's) are prefetched, 1/joints of
// them per joint.
template <typename T>
inline void hierarchyGroup(const std::int32_t* parents, const std::uint32_t* order,
                           std::size_t joints, const BasicVQM<T>* locals, BasicVQM<T>* models,
                           int n, bool packedLayout, std::size_t nextCount) {
    LanesVQM<T> bufA{}, bufB{}, child{};  // initialised: GCC cannot see that loadLanes fills them
    LanesVQM<T>* last = &bufA;            // the model of joint lastJoint, already in lanes
    LanesVQM<T>* next = &bufB;
    std::int64_t lastJoint = -1;
    const BasicVQM<T>* nextLocals = locals + static_cast<std::size_t>(n) * joints;
    BasicVQM<T>* nextModels = models + static_cast<std::size_t>(n) * joints;
    const std::size_t nextBytes = nextCount * sizeof(BasicVQM<T>);
    for (std::size_t k = 0; k < joints; ++k) {
        if (nextBytes != 0) {
            const std::size_t from = k * nextBytes / joints, to = (k + 1) * nextBytes / joints;
            prefetchRange(nextLocals, from, to, false);
            prefetchRange(nextModels, from, to, true);
        }
        const std::uint32_t j = order[k];
        const std::int32_t p = parents[j];
        if (p < 0) {
            for (int l = 0; l < n; ++l) models[l * joints + j] = locals[l * joints + j];
            lastJoint = -1;
            continue;
        }
        // A child that directly follows its parent in `order` reuses it from the lanes.
        if (p != lastJoint) loadLanes(*last, models + p, joints, n, packedLayout);
        loadLanes(child, locals + j, joints, n, packedLayout);
        composeLanes(*last, child, *next);
        storeLanes(*next, models + j, joints, n, packedLayout);
        std::swap(last, next);
        lastJoint = j;
    }
}

template <typename T>
void hierarchyKernel(const std::int32_t* parents, const std::uint32_t* order, std::size_t joints,
                     const BasicVQM<T>* locals, BasicVQM<T>* models, std::size_t instances,
                     bool packedLayout) noexcept {
    constexpr std::size_t L = static_cast<std::size_t>(LanesVQM<T>::L);
    for (std::size_t i = 0; i < instances; i += L) {
        const std::size_t n = std::min(L, instances - i);
        const std::size_t after = instances - i - n;
        hierarchyGroup<T>(parents, order, joints, locals + i * joints, models + i * joints,
                          static_cast<int>(n), packedLayout, std::min(L, after) * joints);
    }
}
