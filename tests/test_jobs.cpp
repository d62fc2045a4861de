// Tests for jobs.hpp, the CPU reference jobs that every GPU job is compared with:
// TransformPointsJob (layouts, aliasing, normals, every refusal) and LocalToModelJob (against a
// chain of double 4x4 matrices on random shuffled trees, and every refusal). A failed job must
// leave its outputs untouched.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <type_traits>
#include <vector>

#include <gtest/gtest.h>

#include "vqm/hierarchy.hpp"
#include "vqm/jobs.hpp"
#include "vqm/vqm.hpp"
#include "vqm_test_support.hpp"

namespace vqm::test {
namespace {

VQM_SCALAR_TEST_SUITE(PointsJob);
VQM_SCALAR_TEST_SUITE(ModelJob);

template <typename T>
constexpr T kSentinel = T(-12345.5);

// `count` random points in [-5,5]^3 stored with `stride`; the padding holds the sentinel.
template <typename T>
std::vector<T> stridedBuffer(Random& rng, std::size_t count, std::size_t stride) {
    std::vector<T> b(count * stride + 3, kSentinel<T>);  // + 3: slack after the last record
    for (std::size_t i = 0; i < count; ++i)
        for (int k = 0; k < 3; ++k) b[i * stride + k] = T(rng.uniform(-5, 5));
    return b;
}
template <typename T>
Vec3<T> at(const std::vector<T>& b, std::size_t i, std::size_t stride) {
    return Vec3<T>(b[i * stride], b[i * stride + 1], b[i * stride + 2]);
}
template <typename T>
StridedPoints<const T> in(const std::vector<T>& b, std::size_t count, std::size_t stride,
                          std::size_t offset = 0) {
    return {b.data() + offset, count, stride};
}
template <typename T>
StridedPoints<T> out(std::vector<T>& b, std::size_t count, std::size_t stride,
                     std::size_t offset = 0) {
    return {b.data() + offset, count, stride};
}

// Checks output records against the double oracle, and that padding still holds the sentinel.
template <typename T>
void expectTransformed(const BasicVQM<T>& t, const std::vector<T>& input, std::size_t inStride,
                       const std::vector<T>& output, std::size_t outStride, std::size_t count) {
    const glm::dmat4 m = oracleMatrix(toDouble(t));
    double worst = 0.0;
    for (std::size_t i = 0; i < count; ++i) {
        const Vec3<double> want = applyMatrix(m, Vec3<double>(at(input, i, inStride)));
        worst = std::max(worst, maxRelErr(at(output, i, outStride), want));
    }
    EXPECT_LT(worst, tolerance<T>());
    for (std::size_t e = 0; e < output.size(); ++e) {
        const bool data = e < count * outStride && e % outStride < 3;
        if (!data) {
            ASSERT_EQ(output[e], kSentinel<T>) << "padding element " << e << " was written";
        }
    }
}

template <typename T>
BasicVQM<T> randomTransform(Random& rng) {
    return rng.vqm(true).cast<T>();
}

// ---------------------------------------------------------------------------------------------
// TransformPointsJob.

TYPED_TEST(PointsJob, PackedAndStridedLayouts) {
    using T = TypeParam;
    Random rng(301);
    const std::size_t counts[] = {1, 2, 3, 7, 64, 1001};
    const std::size_t strides[][2] = {{3, 3}, {4, 4}, {7, 7}, {3, 4}, {7, 3}, {4, 7}};
    for (std::size_t count : counts)
        for (const auto& s : strides) {
            const BasicVQM<T> t = randomTransform<T>(rng);
            const std::vector<T> input = stridedBuffer<T>(rng, count, s[0]);
            std::vector<T> output(count * s[1] + 3, kSentinel<T>);
            const TransformPointsJob<T> job{
                t, in(input, count, s[0]), out(output, count, s[1]), {}, {}};
            ASSERT_TRUE(job.validate().ok());
            ASSERT_TRUE(job.run().ok());
            SCOPED_TRACE(testing::Message()
                         << count << " points, strides " << s[0] << " -> " << s[1]);
            expectTransformed(t, input, s[0], output, s[1], count);
        }
}

TYPED_TEST(PointsJob, PackedHelper) {
    using T = TypeParam;
    std::vector<T> xyz(12, T(1));
    const auto p = packed(std::span<T>(xyz));
    EXPECT_EQ(p.count, 4u);
    EXPECT_EQ(p.stride, 3u);
    EXPECT_EQ(p.extent(), 12u);
    const auto c = packed(std::span<const T>(xyz));
    EXPECT_EQ(c.data, xyz.data());
    EXPECT_EQ(c.count, 4u);
    EXPECT_EQ((StridedPoints<T>{xyz.data(), 2, 7}.extent()), 10u);
    EXPECT_EQ((StridedPoints<T>{}.extent()), 0u);
    EXPECT_TRUE((StridedPoints<T>{}.empty()));
}

TYPED_TEST(PointsJob, NormalsByInverseTranspose) {
    using T = TypeParam;
    Random rng(302);
    for (std::size_t stride : {3u, 4u, 7u}) {
        const std::size_t count = 500;
        const BasicVQM<T> t = randomTransform<T>(rng);
        const std::vector<T> points = stridedBuffer<T>(rng, count, stride);
        const std::vector<T> normals = stridedBuffer<T>(rng, count, stride);
        std::vector<T> pointsOut(count * stride + 3, kSentinel<T>),
            normalsOut(count * stride + 3, kSentinel<T>);
        const TransformPointsJob<T> job{t, in(points, count, stride), out(pointsOut, count, stride),
                                        in(normals, count, stride), out(normalsOut, count, stride)};
        ASSERT_TRUE(job.run().ok());
        expectTransformed(t, points, stride, pointsOut, stride, count);
        const VQMd td = toDouble(t);
        double worst = 0.0;
        for (std::size_t i = 0; i < count; ++i) {
            const Vec3<T> got = at(normalsOut, i, stride);
            const Vec3<T> n = at(normals, i, stride);
            EXPECT_LT(maxRelErr(got, Vec3<double>(transformNormal(t, n).value())), tolerance<T>());
            // Unit, and perpendicular to the transformed tangents of the surface.
            const Vec3<double> nd = glm::normalize(Vec3<double>(n));
            const Vec3<double> t1 = glm::normalize(glm::cross(nd, Vec3<double>(0.6, 0.8, 0.0)));
            const Vec3<double> lt = transformVector(td, t1);
            worst = std::max({worst, std::abs(double(glm::length(got)) - 1.0),
                              std::abs(glm::dot(Vec3<double>(got), lt)) / glm::length(lt)});
        }
        EXPECT_LT(worst, tolerance<T>()) << "stride " << stride;
        for (std::size_t e = count * stride; e < normalsOut.size(); ++e)
            ASSERT_EQ(normalsOut[e], kSentinel<T>);
    }
}

TYPED_TEST(PointsJob, InPlaceIsAllowed) {
    using T = TypeParam;
    Random rng(303);
    for (std::size_t stride : {3u, 4u, 7u}) {
        const std::size_t count = 257;
        const BasicVQM<T> t = randomTransform<T>(rng);
        const std::vector<T> original = stridedBuffer<T>(rng, count, stride);
        std::vector<T> points = original;
        std::vector<T> normals = stridedBuffer<T>(rng, count, stride);
        const std::vector<T> originalNormals = normals;
        const TransformPointsJob<T> job{t, in(points, count, stride), out(points, count, stride),
                                        in(normals, count, stride), out(normals, count, stride)};
        ASSERT_TRUE(job.validate().ok()) << job.validate().error().message;
        ASSERT_TRUE(job.run().ok());
        expectTransformed(t, original, stride, points, stride, count);
        for (std::size_t i = 0; i < count; ++i) {
            const Vec3<T> want = transformNormal(t, at(originalNormals, i, stride)).value();
            ASSERT_LT(maxRelErr(at(normals, i, stride), Vec3<double>(want)), tolerance<T>()) << i;
        }
    }
}

// sameArray() is the one in-place rule every back end uses: same data and stride, point i of one
// is point i of the other. Counts are a size question, refused by validate() as size_mismatch.
TEST(StridedPoints, SameArrayIsSameDataAndStride) {
    std::vector<float> a(40, 1.0f);
    const StridedPoints<const float> in{a.data(), 10, 4};
    EXPECT_TRUE(sameArray(in, StridedPoints<float>{a.data(), 10, 4}));
    EXPECT_TRUE(sameArray(in, StridedPoints<float>{a.data(), 9, 4})) << "counts are not compared";
    EXPECT_FALSE(sameArray(in, StridedPoints<float>{a.data(), 10, 3})) << "another stride";
    EXPECT_FALSE(sameArray(in, StridedPoints<float>{a.data() + 1, 10, 4})) << "shifted";
    EXPECT_TRUE(overlaps(in, StridedPoints<float>{a.data() + 36, 1, 3}));
    EXPECT_FALSE(overlaps(in, StridedPoints<float>{a.data() + 39, 0, 3})) << "empty";
    EXPECT_FALSE(overlaps(StridedPoints<const float>{a.data(), 3, 3},
                          StridedPoints<float>{a.data() + 9, 3, 3}))
        << "adjacent";
    // In place with another count: the size error, not an overlap error.
    const TransformPointsJob<float> job{VQM(), {a.data(), 10, 4}, {a.data(), 9, 4}, {}, {}};
    const Status s = job.validate();
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, Errc::size_mismatch) << s.error().message;
}

TYPED_TEST(PointsJob, ZeroPoints) {
    using T = TypeParam;
    const BasicVQM<T> singular(Vec3<T>(T(1)), Quat<T>(T(1), T(0), T(0), T(0)), Mat3<T>(T(0)));
    const TransformPointsJob<T> none{singular, {}, {}, {}, {}};
    EXPECT_TRUE(none.validate().ok());
    EXPECT_TRUE(none.run().ok());
    std::vector<T> buffer(6, kSentinel<T>);
    const TransformPointsJob<T> empty{
        BasicVQM<T>(), in(buffer, 0, 3), out(buffer, 0, 3, 1), {}, {}};
    EXPECT_TRUE(empty.run().ok());
    EXPECT_EQ(buffer, std::vector<T>(6, kSentinel<T>));
}

TYPED_TEST(PointsJob, SingularMAppliesToPointsButNotNormals) {
    using T = TypeParam;
    Random rng(304);
    const BasicVQM<T> flat(Vec3<T>(T(1)), Quat<T>(rng.unitQuat()),
                           diagonal(Vec3<T>(T(2), T(0), T(1))));
    const std::vector<T> points = stridedBuffer<T>(rng, 10, 3);
    std::vector<T> pointsOut(33, kSentinel<T>);
    // Points alone: a zero scale is a valid transform.
    const TransformPointsJob<T> ok{flat, in(points, 10, 3), out(pointsOut, 10, 3), {}, {}};
    ASSERT_TRUE(ok.run().ok());
    expectTransformed(flat, points, 3, pointsOut, 3, 10);
    // With normals: no inverse transpose; refused, outputs untouched.
    std::fill(pointsOut.begin(), pointsOut.end(), kSentinel<T>);
    std::vector<T> normalsOut(33, kSentinel<T>);
    const TransformPointsJob<T> job{flat, in(points, 10, 3), out(pointsOut, 10, 3),
                                    in(points, 10, 3), out(normalsOut, 10, 3)};
    const Status s = job.run();
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, Errc::singular_matrix) << s.error().message;
    EXPECT_EQ(job.validate().error().code, Errc::singular_matrix);
    EXPECT_EQ(pointsOut, std::vector<T>(33, kSentinel<T>));
    EXPECT_EQ(normalsOut, std::vector<T>(33, kSentinel<T>));
}

TYPED_TEST(PointsJob, NonFiniteCoordinatesPassThrough) {
    using T = TypeParam;
    const T nan = std::numeric_limits<T>::quiet_NaN();
    std::vector<T> points{T(1), nan, T(2), T(1), T(2), T(3)};
    std::vector<T> normals{T(0), T(0), T(0), T(0), T(0), T(1)};
    std::vector<T> pointsOut(6, kSentinel<T>), normalsOut(6, kSentinel<T>);
    const BasicVQM<T> t(Vec3<T>(T(1)), Quat<T>(T(1), T(0), T(0), T(0)), Mat3<T>(T(2)));
    const TransformPointsJob<T> job{t, in(points, 2, 3), out(pointsOut, 2, 3), in(normals, 2, 3),
                                    out(normalsOut, 2, 3)};
    ASSERT_TRUE(job.run().ok());
    EXPECT_TRUE(std::isnan(pointsOut[1]));
    EXPECT_EQ(at(pointsOut, 1, 3), Vec3<T>(T(3), T(5), T(7)));
    EXPECT_TRUE(std::isnan(normalsOut[0]));  // a zero normal has no direction
    EXPECT_EQ(at(normalsOut, 1, 3), Vec3<T>(T(0), T(0), T(1)));
}

// A job that must be refused with `code`, leaving every output element as it was.
template <typename T>
void expectPointsRefused(const TransformPointsJob<T>& job, Errc code,
                         const std::vector<std::vector<T>*>& outputs, const char* what) {
    std::vector<std::vector<T>> before;
    for (auto* o : outputs) before.push_back(*o);
    const Status v = job.validate();
    const Status r = job.run();
    ASSERT_FALSE(v.ok()) << what;
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(v.error().code, code) << what << ": " << v.error().message;
    EXPECT_EQ(r.error().code, code) << what;
    EXPECT_FALSE(r.error().message.empty());
    for (std::size_t k = 0; k < outputs.size(); ++k)
        EXPECT_EQ(*outputs[k], before[k]) << what << ": output written";
}

TYPED_TEST(PointsJob, OverlapIsRefused) {
    using T = TypeParam;
    Random rng(305);
    const BasicVQM<T> t = randomTransform<T>(rng);
    const std::size_t n = 20;
    std::vector<T> a = stridedBuffer<T>(rng, n + 4, 7);
    std::vector<T> b = stridedBuffer<T>(rng, n + 4, 7);
    std::vector<T> c = stridedBuffer<T>(rng, n + 4, 7);
    std::vector<T> d = stridedBuffer<T>(rng, n + 4, 7);
    const std::vector<std::vector<T>*> all{&a, &b, &c, &d};
    const Errc bad = Errc::invalid_argument;
    // Points shifted by one record, or by one element, over their own input.
    expectPointsRefused<T>({t, in(a, n, 3), out(a, n, 3, 3), {}, {}}, bad, all,
                           "output one point later");
    expectPointsRefused<T>({t, in(a, n, 3, 3), out(a, n, 3), {}, {}}, bad, all,
                           "output one point earlier");
    expectPointsRefused<T>({t, in(a, n, 3), out(a, n, 3, 1), {}, {}}, bad, all,
                           "output one element later");
    expectPointsRefused<T>({t, in(a, 10, 7), out(a, 10, 7, 7 * 9), {}, {}}, bad, all,
                           "last record over first");
    // Same start but another stride is not in place.
    expectPointsRefused<T>({t, in(a, n, 4), out(a, n, 3), {}, {}}, bad, all,
                           "same data, other stride");
    expectPointsRefused<T>({t, in(a, n, 7), out(a, n, 4), {}, {}}, bad, all,
                           "same data, other stride 7/4");
    // Interleaved records sharing one range are refused too (the ranges overlap).
    expectPointsRefused<T>({t, in(a, n, 7), out(a, n, 7, 3), {}, {}}, bad, all,
                           "interleaved point arrays");
    // Normals: the same rules, and no output may overlap another output or the other input.
    expectPointsRefused<T>({t, in(a, n, 3), out(b, n, 3), in(c, n, 3), out(c, n, 3, 3)}, bad, all,
                           "normals shifted");
    expectPointsRefused<T>({t, in(a, n, 3), out(b, n, 3), in(c, n, 3), out(b, n, 3, 6)}, bad, all,
                           "point and normal outputs");
    expectPointsRefused<T>({t, in(a, n, 3), out(b, n, 3), in(c, n, 3), out(b, n, 3)}, bad, all,
                           "point and normal outputs identical");
    expectPointsRefused<T>({t, in(a, n, 3), out(b, n, 3), in(b, n, 3), out(d, n, 3)}, bad, all,
                           "point output over the normal input");
    expectPointsRefused<T>({t, in(a, n, 3), out(b, n, 3), in(c, n, 3), out(a, n, 3)}, bad, all,
                           "normal output over the point input");
    // Disjoint neighbours in one buffer are fine.
    const TransformPointsJob<T> neighbours{t, in(a, n, 3), out(a, n, 3, 3 * n), {}, {}};
    EXPECT_TRUE(neighbours.run().ok()) << neighbours.validate().error().message;
    // Reading points and normals from one array is fine: inputs may overlap each other.
    const TransformPointsJob<T> shared{t, in(a, n, 3), out(b, n, 3), in(a, n, 3), out(c, n, 3)};
    EXPECT_TRUE(shared.run().ok());
}

TYPED_TEST(PointsJob, OverlapWouldCorruptNormals) {
    // Why a point output may not overlap the normal input: the job writes points first, so a
    // shared range would feed points into the normal pass.
    using T = TypeParam;
    Random rng(306);
    const BasicVQM<T> t = randomTransform<T>(rng);
    std::vector<T> points = stridedBuffer<T>(rng, 8, 3), shared = stridedBuffer<T>(rng, 8, 3);
    std::vector<T> normalsOut(27, kSentinel<T>);
    const TransformPointsJob<T> job{t, in(points, 8, 3), out(shared, 8, 3), in(shared, 8, 3),
                                    out(normalsOut, 8, 3)};
    const Status s = job.run();
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, Errc::invalid_argument);
}

TYPED_TEST(PointsJob, SizeMismatchAndBadLayoutsAreRefused) {
    using T = TypeParam;
    Random rng(307);
    const BasicVQM<T> t = randomTransform<T>(rng);
    std::vector<T> a = stridedBuffer<T>(rng, 10, 4), b = stridedBuffer<T>(rng, 10, 4);
    std::vector<T> c = stridedBuffer<T>(rng, 10, 4), d = stridedBuffer<T>(rng, 10, 4);
    const std::vector<std::vector<T>*> all{&b, &d};
    const Errc size = Errc::size_mismatch, bad = Errc::invalid_argument;
    expectPointsRefused<T>({t, in(a, 10, 3), out(b, 9, 3), {}, {}}, size, all, "output shorter");
    expectPointsRefused<T>({t, in(a, 9, 3), out(b, 10, 3), {}, {}}, size, all, "output longer");
    expectPointsRefused<T>({t, in(a, 5, 3), {}, {}, {}}, size, all, "no output");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 3), in(c, 5, 3), {}}, size, all,
                           "normals without output");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 3), {}, out(d, 5, 3)}, size, all,
                           "normal output without input");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 3), in(c, 4, 3), out(d, 5, 3)}, size, all,
                           "normal counts");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 3), in(c, 4, 3), out(d, 4, 3)}, size, all,
                           "4 normals for 5 points");
    expectPointsRefused<T>({t, in(a, 5, 2), out(b, 5, 3), {}, {}}, bad, all, "input stride 2");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 0), {}, {}}, bad, all, "output stride 0");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 3), in(c, 5, 1), out(d, 5, 3)}, bad, all,
                           "normal stride 1");
    expectPointsRefused<T>({t, {nullptr, 5, 3}, out(b, 5, 3), {}, {}}, bad, all, "null input");
    expectPointsRefused<T>({t, in(a, 5, 3), {nullptr, 5, 3}, {}, {}}, bad, all, "null output");
    expectPointsRefused<T>({t, in(a, 5, 3), out(b, 5, 3), in(c, 5, 3), {nullptr, 5, 3}}, bad, all,
                           "null normal output");
}

// ---------------------------------------------------------------------------------------------
// LocalToModelJob.

// Local transforms with moderate scale so that deep chains stay well conditioned.
template <typename T>
std::vector<BasicVQM<T>> randomLocals(Random& rng, std::size_t count) {
    std::vector<BasicVQM<T>> locals;
    locals.reserve(count);
    for (std::size_t i = 0; i < count; ++i) {
        const Mat3<double> M = i % 3 == 0 ? 0.6 * rng.generalMatrix() : rng.diagonalScale(0.6, 1.6);
        locals.push_back(VQMd(rng.vec(-2, 2), rng.unitQuat(), M).cast<T>());
    }
    return locals;
}

// The oracle: model[j] = model[parent] * local[j] as double 4x4 matrices, by walking up.
template <typename T>
std::vector<glm::dmat4> referenceModels(const std::vector<std::int32_t>& parents,
                                        const std::vector<BasicVQM<T>>& locals,
                                        std::size_t instances) {
    const std::size_t n = parents.size();
    std::vector<glm::dmat4> models(locals.size());
    for (std::size_t i = 0; i < instances; ++i)
        for (std::size_t j = 0; j < n; ++j) {
            glm::dmat4 m = oracleMatrix(toDouble(locals[i * n + j]));
            for (std::int32_t p = parents[j]; p >= 0; p = parents[p])
                m = oracleMatrix(toDouble(locals[i * n + p])) * m;
            models[i * n + j] = m;
        }
    return models;
}

// Largest error relative to max(1, largest entry of the reference matrix).
template <typename T>
double modelErr(const BasicVQM<T>& got, const glm::dmat4& want) {
    double scale = 1.0;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) scale = std::max(scale, std::abs(want[c][r]));
    const double e = maxAbsDiff(glm::dmat4(toMatrix(got)), want) / scale;
    return std::isnan(e) ? std::numeric_limits<double>::infinity() : e;
}

TYPED_TEST(ModelJob, MatchesMatrixChainOnShuffledTrees) {
    using T = TypeParam;
    Random rng(401);
    double worst = 0.0;
    for (int tree = 0; tree < 40; ++tree) {
        const auto parents = randomForest(rng, rng.integer(1, 60));
        const std::size_t n = parents.size(), instances = std::size_t(rng.integer(1, 12));
        const auto locals = randomLocals<T>(rng, n * instances);
        const auto want = referenceModels(parents, locals, instances);

        std::vector<BasicVQM<T>> models(locals.size());
        const LocalToModelJob<T> job{parents, nullptr, instances, locals, models};
        ASSERT_TRUE(job.validate().ok()) << job.validate().error().message;
        ASSERT_TRUE(job.run().ok());
        for (std::size_t k = 0; k < models.size(); ++k) {
            worst = std::max(worst, modelErr(models[k], want[k]));
            if (parents[k % n] < 0) {  // roots are copied
                ASSERT_EQ(models[k].v(), locals[k].v());
                ASSERT_EQ(models[k].M(), locals[k].M());
                ASSERT_EQ(models[k].q().w, locals[k].q().w);
            }
        }

        // Precomputed levels give exactly the same result.
        const HierarchyLevels levels = analyzeHierarchy(parents).value();
        std::vector<BasicVQM<T>> again(locals.size());
        const LocalToModelJob<T> withLevels{parents, &levels, instances, locals, again};
        ASSERT_TRUE(withLevels.run().ok()) << withLevels.validate().error().message;
        for (std::size_t k = 0; k < models.size(); ++k) {
            ASSERT_EQ(again[k].v(), models[k].v()) << k;
            ASSERT_EQ(again[k].M(), models[k].M()) << k;
        }
    }
    EXPECT_LT(worst, tolerance<T>());
}

TYPED_TEST(ModelJob, EmptyInputs) {
    using T = TypeParam;
    const std::vector<std::int32_t> none;
    const LocalToModelJob<T> empty{none, nullptr, 5, {}, {}};
    EXPECT_TRUE(empty.run().ok());
    const std::vector<std::int32_t> two{-1, 0};
    const LocalToModelJob<T> noInstances{two, nullptr, 0, {}, {}};
    EXPECT_TRUE(noInstances.run().ok());
}

template <typename T>
void expectModelsRefused(const LocalToModelJob<T>& job, Errc code,
                         const std::vector<BasicVQM<T>>& models, const char* what) {
    const std::vector<BasicVQM<T>> before = models;
    const Status v = job.validate();
    const Status r = job.run();
    ASSERT_FALSE(v.ok()) << what;
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(v.error().code, code) << what << ": " << v.error().message;
    EXPECT_EQ(r.error().code, code) << what;
    for (std::size_t k = 0; k < models.size(); ++k) {
        ASSERT_EQ(models[k].v(), before[k].v()) << what << ": model " << k << " written";
        ASSERT_EQ(models[k].M(), before[k].M()) << what << ": model " << k << " written";
    }
}

TYPED_TEST(ModelJob, SizeMismatchesAreRefused) {
    using T = TypeParam;
    Random rng(402);
    const std::vector<std::int32_t> parents{-1, 0, 1, 0};
    const auto locals = randomLocals<T>(rng, 12);
    const auto marker = randomLocals<T>(rng, 13);
    std::vector<BasicVQM<T>> models = marker;
    const std::span<const BasicVQM<T>> l(locals);
    const std::span<BasicVQM<T>> m(models);
    const Errc size = Errc::size_mismatch;
    expectModelsRefused<T>({parents, nullptr, 3, l.first(11), m.first(11)}, size, models,
                           "locals short");
    expectModelsRefused<T>({parents, nullptr, 2, l, m.first(12)}, size, models, "locals long");
    expectModelsRefused<T>({parents, nullptr, 3, l, m.first(11)}, size, models, "models short");
    expectModelsRefused<T>({parents, nullptr, 3, l, m}, size, models, "models long");
    // An instance count whose product with the joint count overflows.
    expectModelsRefused<T>(
        {parents, nullptr, std::numeric_limits<std::size_t>::max() / 2, l, m.first(12)}, size,
        models, "instances overflow");
    // Levels of another hierarchy size.
    const HierarchyLevels three = analyzeHierarchy(std::vector<std::int32_t>{-1, 0, 1}).value();
    expectModelsRefused<T>({parents, &three, 3, l, m.first(12)}, size, models,
                           "levels of 3 joints");
    // No joints but some transforms.
    expectModelsRefused<T>({{}, nullptr, 1, l.first(0), m.first(1)}, size, models, "no joints");
}

TYPED_TEST(ModelJob, OverlapIsRefused) {
    using T = TypeParam;
    Random rng(403);
    const std::vector<std::int32_t> parents{-1, 0, 1};
    std::vector<BasicVQM<T>> buffer = randomLocals<T>(rng, 8);
    const std::span<BasicVQM<T>> b(buffer);
    const Errc bad = Errc::invalid_argument;
    expectModelsRefused<T>({parents, nullptr, 2, b.first(6), b.first(6)}, bad, buffer,
                           "same storage");
    expectModelsRefused<T>({parents, nullptr, 2, b.first(6), b.subspan(1, 6)}, bad, buffer,
                           "models one later");
    expectModelsRefused<T>({parents, nullptr, 2, b.subspan(2, 6), b.first(6)}, bad, buffer,
                           "locals two later");
    expectModelsRefused<T>({parents, nullptr, 1, b.subspan(0, 3), b.subspan(2, 3)}, bad, buffer,
                           "one shared transform");
    // Adjacent ranges of one buffer are fine.
    const LocalToModelJob<T> adjacent{parents, nullptr, 1, b.first(3), b.subspan(3, 3)};
    EXPECT_TRUE(adjacent.run().ok());
}

TYPED_TEST(ModelJob, BadHierarchiesAreRefused) {
    using T = TypeParam;
    Random rng(404);
    const auto locals = randomLocals<T>(rng, 8);
    std::vector<BasicVQM<T>> models = randomLocals<T>(rng, 8);
    const std::span<const BasicVQM<T>> l(locals);
    const std::span<BasicVQM<T>> m(models);
    const std::vector<std::int32_t> cycle{-1, 2, 3, 1}, self{-1, 1, 0, 0}, outOfRange{-1, 0, 4, 0},
        negative{-1, -2, 0, 0};
    expectModelsRefused<T>({cycle, nullptr, 2, l, m}, Errc::hierarchy_cycle, models, "cycle");
    expectModelsRefused<T>({self, nullptr, 2, l, m}, Errc::hierarchy_cycle, models, "self-parent");
    expectModelsRefused<T>({outOfRange, nullptr, 2, l, m}, Errc::index_out_of_range, models,
                           "parent n");
    expectModelsRefused<T>({negative, nullptr, 2, l, m}, Errc::index_out_of_range, models,
                           "parent -2");
}

TYPED_TEST(ModelJob, PrecomputedLevelsMustMatchTheParents) {
    // run() trusts the levels' order: levels of another hierarchy with the same joint count
    // must be refused, not used to read parents that are not computed yet or out of range.
    using T = TypeParam;
    Random rng(405);
    const auto locals = randomLocals<T>(rng, 4);
    // One spare transform after the models span, so that a wrong read stays inside the vector.
    std::vector<BasicVQM<T>> storage = randomLocals<T>(rng, 5);
    const std::span<BasicVQM<T>> m = std::span<BasicVQM<T>>(storage).first(4);
    const std::vector<std::int32_t> chain{-1, 0, 1, 2};
    const HierarchyLevels chainLevels = analyzeHierarchy(chain).value();
    // A valid job first, as the control.
    EXPECT_TRUE((LocalToModelJob<T>{chain, &chainLevels, 1, locals, m}.validate().ok()));

    const std::vector<std::int32_t> reversed{1, 2, 3, -1};  // valid, but another order
    const std::vector<std::int32_t> cycle{1, 0, 3, 2};
    const std::vector<std::int32_t> outOfRange{-1, 0, 1, 4};
    const std::vector<std::int32_t> self{-1, 0, 2, 2};
    const auto check = [&](const std::vector<std::int32_t>& parents, const char* what) {
        const LocalToModelJob<T> job{parents, &chainLevels, 1, locals, m};
        const Status s = job.validate();
        EXPECT_FALSE(s.ok()) << what;
        const std::vector<BasicVQM<T>> before(storage);
        EXPECT_FALSE(job.run().ok()) << what;
        for (std::size_t k = 0; k < storage.size(); ++k)
            ASSERT_EQ(storage[k].v(), before[k].v()) << what;
    };
    check(reversed, "levels of another tree");
    check(cycle, "cyclic parents");
    check(outOfRange, "parent out of range");
    check(self, "self-parent");
    // A levels object whose order names a joint outside the array.
    HierarchyLevels broken = chainLevels;
    broken.order[3] = 7;
    EXPECT_FALSE((LocalToModelJob<T>{chain, &broken, 1, locals, m}.validate().ok()));
    broken = chainLevels;
    broken.order.pop_back();
    EXPECT_FALSE((LocalToModelJob<T>{chain, &broken, 1, locals, m}.validate().ok()));
}

}  // namespace
}  // namespace vqm::test
