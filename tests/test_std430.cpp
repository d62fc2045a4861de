// Tests for std430.hpp: the C++ mirrors of the shader structs. pack/unpack round trips, the
// exact element placement the shaders read (q as x, y, z, w; M by columns padded to vec4), and
// that packAffine's rows reproduce toMatrix() and formula (1).
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "vqm/std430.hpp"
#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

using gpu::AffineStd430;
using gpu::VQMStd430;

constexpr int kCases = 4000;

VQM randomVQM(Random& rng, bool general) {
    return rng.vqm(general).cast<float>();
}

std::ptrdiff_t byteOffset(const void* base, const void* member) {
    return static_cast<const char*>(member) - static_cast<const char*>(base);
}

TEST(Std430, LayoutOffsets) {
    // The static_asserts in the header pin the struct offsets; these pin the array strides.
    const VQMStd430 g{};
    EXPECT_EQ(byteOffset(&g, &g.v[3]), 12);
    EXPECT_EQ(byteOffset(&g, &g.q[3]), 28);
    EXPECT_EQ(byteOffset(&g, &g.M[1][0]), 48);  // a mat3 column is padded to a vec4
    EXPECT_EQ(byteOffset(&g, &g.M[2][2]), 72);
    const AffineStd430 a{};
    EXPECT_EQ(byteOffset(&a, &a.rows[1][0]), 16);
    EXPECT_EQ(byteOffset(&a, &a.rows[2][3]), 44);
}

TEST(Std430, PackPlacesEveryElement) {
    const VQM t(Vec3<float>(1, 2, 3), quatWXYZ(0.5f, 0.5f, -0.5f, 0.5f),
                Mat3<float>(4, 5, 6, 7, 8, 9, 10, 11, 12));  // columns (4,5,6), (7,8,9), (10,11,12)
    const VQMStd430 g = gpu::pack(t);
    float flat[20];
    static_assert(sizeof(flat) == sizeof(g));
    std::memcpy(flat, &g, sizeof(g));
    const float want[20] = {1,    2,     3,    0,     // v, w = 0 (a pure quaternion)
                            0.5f, -0.5f, 0.5f, 0.5f,  // q as x, y, z, w
                            4,    5,     6,    0,     // M column 0
                            7,    8,     9,    0,     // M column 1
                            10,   11,    12,   0};    // M column 2
    for (int i = 0; i < 20; ++i) EXPECT_EQ(flat[i], want[i]) << "float " << i;
}

TEST(Std430, PackUnpackRoundTrip) {
    Random rng(501);
    for (int i = 0; i < kCases; ++i) {
        const VQM t = randomVQM(rng, i % 2 == 1);
        const VQM back = gpu::unpack(gpu::pack(t)).value();
        ASSERT_EQ(back.v(), t.v()) << i;
        ASSERT_EQ(back.M(), t.M()) << i;
        // unpack renormalises q; a unit q changes by rounding at most.
        const float ulp2 = 2 * std::numeric_limits<float>::epsilon();
        ASSERT_NEAR(back.q().w, t.q().w, ulp2) << i;
        ASSERT_NEAR(back.q().x, t.q().x, ulp2) << i;
        ASSERT_NEAR(back.q().y, t.q().y, ulp2) << i;
        ASSERT_NEAR(back.q().z, t.q().z, ulp2) << i;
        ASSERT_TRUE(approxEqual(back, t, 64 * std::numeric_limits<float>::epsilon())) << i;
    }
}

TEST(Std430, UnpackRenormalisesQuaternion) {
    VQMStd430 g = gpu::pack(VQM());
    g.q[0] = 0.0f;
    g.q[1] = 0.0f;
    g.q[2] = 3.0f;  // z
    g.q[3] = 4.0f;  // w
    const VQM t = gpu::unpack(g).value();
    EXPECT_FLOAT_EQ(t.q().w, 0.8f);
    EXPECT_FLOAT_EQ(t.q().z, 0.6f);
    EXPECT_EQ(t.q().x, 0.0f);
    EXPECT_EQ(t.q().y, 0.0f);
}

TEST(Std430, UnpackRefusesBrokenResults) {
    const float nan = std::numeric_limits<float>::quiet_NaN(),
                inf = std::numeric_limits<float>::infinity();
    const VQMStd430 good =
        gpu::pack(VQM(Vec3<float>(1), quatWXYZ(1.0f, 0.0f, 0.0f, 0.0f), Mat3<float>(2)));
    ASSERT_TRUE(gpu::unpack(good).ok());

    VQMStd430 zero = good;
    for (float& c : zero.q) c = 0.0f;
    EXPECT_EQ(gpu::unpack(zero).error().code, Errc::zero_quaternion);
    for (int k = 0; k < 4; ++k) {
        VQMStd430 g = good;
        g.q[k] = k % 2 ? nan : inf;
        EXPECT_EQ(gpu::unpack(g).error().code, Errc::non_finite) << "q " << k;
    }
    for (int k = 0; k < 3; ++k) {
        VQMStd430 g = good;
        g.v[k] = nan;
        EXPECT_EQ(gpu::unpack(g).error().code, Errc::non_finite) << "v " << k;
    }
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) {
            VQMStd430 g = good;
            g.M[c][r] = (c + r) % 2 ? -inf : nan;
            EXPECT_EQ(gpu::unpack(g).error().code, Errc::non_finite) << "M " << c << "," << r;
        }
    // The padding is not read: garbage there does not matter.
    VQMStd430 padded = good;
    padded.v[3] = nan;
    for (auto& column : padded.M) column[3] = nan;
    EXPECT_TRUE(gpu::unpack(padded).ok());
}

TEST(Std430, AffineRowsReproduceToMatrix) {
    Random rng(502);
    double worst = 0.0;
    for (int i = 0; i < kCases; ++i) {
        const VQM t = randomVQM(rng, i % 2 == 1);
        const AffineStd430 a = gpu::packAffine(t);
        const Mat4<float> m = t.toMatrix();
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c)
                ASSERT_EQ(a.rows[r][c], m[c][r]) << "case " << i << " row " << r << " col " << c;
        // A point is three dot products of the rows with (p, 1), as the shader does it.
        const Vec3<float> p(rng.vec(-5, 5));
        const Vec4<float> h(p, 1.0f);
        const Vec3<float> got(
            glm::dot(Vec4<float>(a.rows[0][0], a.rows[0][1], a.rows[0][2], a.rows[0][3]), h),
            glm::dot(Vec4<float>(a.rows[1][0], a.rows[1][1], a.rows[1][2], a.rows[1][3]), h),
            glm::dot(Vec4<float>(a.rows[2][0], a.rows[2][1], a.rows[2][2], a.rows[2][3]), h));
        const VQMd td(VQMd::Unchecked{}, Vec3<double>(t.v()), Quat<double>(t.q()),
                      Mat3<double>(t.M()));
        worst = std::max({worst, maxRelErr(got, applyMatrix(oracleMatrix(td), Vec3<double>(p))),
                          maxRelErr(got, Vec3<double>(t * p))});
    }
    EXPECT_LT(worst, kFloatTol);
}

TEST(Std430, AffineOfTestVector3) {
    // MATH.md 8.3: toMatrix columns (0,0,4), (-1,0,0), (0,-3,0), (1,0,5), so rows
    // (0,-1,0 | 1), (0,0,-3 | 0), (4,0,0 | 5).
    const float h = std::sqrt(0.5f);
    const VQM parent(Vec3<float>(0, 0, 5), quatWXYZ(h, h, 0.0f, 0.0f),
                     diagonal(Vec3<float>(1, 2, 3)));
    const VQM child(Vec3<float>(1, 0, 0), quatWXYZ(h, 0.0f, 0.0f, h),
                    diagonal(Vec3<float>(2, 1, 1)));
    const AffineStd430 a = gpu::packAffine(parent * child);
    const float want[3][4] = {{0, -1, 0, 1}, {0, 0, -3, 0}, {4, 0, 0, 5}};
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
            EXPECT_NEAR(a.rows[r][c], want[r][c], 4e-6f) << "row " << r << " col " << c;
}

}  // namespace
}  // namespace vqm::test
