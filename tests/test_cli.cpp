// The vqm command line in process: the transform option parser (every option, both forms, every
// error and its exit-code class), chain resolution against the double-matrix oracle, the point
// text reader and writer at block and batch boundaries, and runVqm's exit codes.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "point_text.hpp"
#include "transform_options.hpp"
#include "vqm_cli_test_support.hpp"
#include "vqm_test_support.hpp"

namespace vqm::cli {
namespace {

using vqm::test::runTool;
using vqm::test::TempFile;
using vqm::test::ToolRun;

using Args = std::vector<std::string_view>;

Result<TransformChain> chainOf(const Args& args) {
    return parseTransformChain(args);
}

VQMd only(const Args& args) {
    auto c = chainOf(args);
    EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error().message);
    if (!c.ok()) return VQMd();
    EXPECT_EQ(c->steps.size(), 1u);
    return c->steps.empty() ? VQMd() : c->steps[0];
}

// The error message of a parse that must fail.
std::string errorOf(const Args& args) {
    auto c = chainOf(args);
    EXPECT_FALSE(c.ok()) << "parsed, but should have failed";
    return c.ok() ? std::string() : c.error().message;
}

void expectSame(const VQMd& a, const VQMd& b, double tol = 1e-12) {
    EXPECT_LE(test::maxAbsDiff(test::oracleMatrix(a), test::oracleMatrix(b)), tol);
}

glm::dmat4 translateM(double x, double y, double z) {
    return glm::translate(glm::dmat4(1.0), {x, y, z});
}
glm::dmat4 rotateM(double deg, double ax, double ay, double az) {
    return glm::rotate(glm::dmat4(1.0), glm::radians(deg), glm::dvec3(ax, ay, az));
}
glm::dmat4 scaleM(double x, double y, double z) {
    return glm::scale(glm::dmat4(1.0), {x, y, z});
}

// ---------------------------------------------------------------------------------------------
// Each option.

TEST(cli_options, TranslateBothForms) {
    const VQMd a = only({"--translate", "1,-2,3.5"});
    const VQMd b = only({"--translate=1,-2,3.5"});
    EXPECT_EQ(a.v(), Vec3<double>(1, -2, 3.5));
    expectSame(a, b);
    EXPECT_EQ(a.M(), Mat3<double>(1.0));
    // Spaces around commas (one quoted argument), a leading '+', exponents.
    EXPECT_EQ(only({"--translate", " +1 , 2e1,-3E-1 "}).v(), Vec3<double>(1, 20, -0.3));
}

TEST(cli_options, RotateIsAxisAngleInDegrees) {
    const VQMd t = only({"--rotate", "0,0,2,90"});  // the axis need not be unit
    const Vec3<double> p = t * Vec3<double>(1, 0, 0);
    EXPECT_NEAR(p.x, 0.0, 1e-15);
    EXPECT_NEAR(p.y, 1.0, 1e-15);
    EXPECT_NEAR(p.z, 0.0, 1e-15);
    expectSame(
        only({"--rotate=1,2,3,-40"}),
        VQMd::make(Vec3<double>(0.0), *quatAxisAngle(Vec3<double>(1, 2, 3), glm::radians(-40.0)),
                   Mat3<double>(1.0))
            .value());
    // Huge and tiny axes are directions too (glm::length alone overflows or underflows).
    for (const char* axis : {"1e200,1e200,0,180", "1e-200,1e-200,0,180", "1e308,1e308,0,180"}) {
        const Vec3<double> q = only({"--rotate", axis}) * Vec3<double>(1, 0, 0);
        EXPECT_NEAR(q.x, 0.0, 1e-15) << axis;
        EXPECT_NEAR(q.y, 1.0, 1e-15) << axis;
        EXPECT_NEAR(q.z, 0.0, 1e-15) << axis;
    }
    // 720 degrees more is the same quaternion, not just the same rotation.
    const VQMd a = only({"--rotate", "1,0,0,30"}), b = only({"--rotate", "1,0,0,750"});
    EXPECT_NEAR(glm::dot(a.q(), b.q()), 1.0, 1e-12);
}

TEST(cli_options, QuatIsWFirstAndNormalised) {
    const VQMd t = only({"--quat", "2,0,0,2"});  // 90 degrees about z, not unit
    EXPECT_NEAR(glm::length(t.q()), 1.0, 1e-15);
    EXPECT_NEAR(t.q().w, std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(t.q().z, std::sqrt(0.5), 1e-15);
    expectSame(t, only({"--rotate", "0,0,1,90"}));
    expectSame(only({"--quat=1,0,0,0"}), VQMd());
}

TEST(cli_options, ScaleUniformOrPerAxis) {
    EXPECT_EQ(only({"--scale", "3"}).M(), Mat3<double>(3.0));
    EXPECT_EQ(only({"--scale=2,-1,0.5"}).M(), diagonal(Vec3<double>(2, -1, 0.5)));
    EXPECT_EQ(only({"--scale", "0"}).M(), Mat3<double>(0.0));  // singular is allowed forward
}

TEST(cli_options, MatrixIsRowMajorInAnyGrouping) {
    const glm::dmat4 want = translateM(1, 2, 3) * rotateM(30, 0, 1, 1) * scaleM(2, 1, 0.5);
    std::vector<std::string> values;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
            char buf[64];
            values.emplace_back(buf, std::to_chars(buf, buf + sizeof buf, want[c][r]).ptr);
        }
    // 16 arguments.
    Args sixteen{"--matrix"};
    for (const auto& v : values) sixteen.push_back(v);
    // One argument, and --matrix=, and four rows.
    std::string joined, rows[4];
    for (std::size_t i = 0; i < 16; ++i) {
        joined += (i ? "," : "") + values[i];
        rows[i / 4] += (i % 4 ? " " : "") + values[i];
    }
    const std::string eq = "--matrix=" + joined;
    for (const Args& args : {sixteen, Args{"--matrix", joined}, Args{eq},
                             Args{"--matrix", rows[0], rows[1], rows[2], rows[3]}}) {
        const VQMd t = only(args);
        EXPECT_LE(test::maxAbsDiff(test::oracleMatrix(t), want), 1e-12);
    }
    // Other options may follow the 16 numbers.
    auto c = chainOf({"--matrix", joined, "--then", "--translate", "1,1,1"});
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->steps.size(), 2u);
}

TEST(cli_options, SingularMatrixIsAllowed) {
    const VQMd t = only({"--matrix", "1,0,0,5, 0,0,0,0, 0,0,1,0, 0,0,0,1"});
    const Vec3<double> p = t * Vec3<double>(1, 2, 3);
    EXPECT_EQ(p, Vec3<double>(6, 0, 3));
}

TEST(cli_options, PartsApplyScaleRotateTranslateInAnyOrder) {
    const glm::dmat4 want = translateM(1, 2, 3) * rotateM(90, 0, 0, 1) * scaleM(2, 1, 1);
    const VQMd a = only({"--scale", "2,1,1", "--rotate", "0,0,1,90", "--translate", "1,2,3"});
    const VQMd b = only({"--translate", "1,2,3", "--scale", "2,1,1", "--rotate", "0,0,1,90"});
    const VQMd c = only({"--rotate=0,0,1,90", "--translate=1,2,3", "--scale=2,1,1"});
    for (const VQMd& t : {a, b, c}) EXPECT_LE(test::maxAbsDiff(test::oracleMatrix(t), want), 1e-14);
    // The README's example: (1,1,1) -> (0,4,4).
    const Vec3<double> p = a * Vec3<double>(1, 1, 1);
    EXPECT_NEAR(p.x, 0.0, 1e-15);
    EXPECT_NEAR(p.y, 4.0, 1e-15);
    EXPECT_NEAR(p.z, 4.0, 1e-15);
}

TEST(cli_options, ThenChainsInApplicationOrder) {
    auto c = chainOf(
        {"--translate", "1,0,0", "--then", "--rotate", "0,0,1,90", "--then", "--scale", "2"});
    ASSERT_TRUE(c.ok()) << c.error().message;
    ASSERT_EQ(c->steps.size(), 3u);
    EXPECT_FALSE(c->invert);
    auto t = resolve(*c);
    ASSERT_TRUE(t.ok());
    // (0,0,0) -> translate (1,0,0) -> rotate (0,1,0) -> scale (0,2,0).
    const Vec3<double> p = *t * Vec3<double>(0, 0, 0);
    EXPECT_NEAR(p.x, 0.0, 1e-15);
    EXPECT_NEAR(p.y, 2.0, 1e-15);
    EXPECT_NEAR(p.z, 0.0, 1e-15);
}

TEST(cli_options, ResolveMatchesTheOracleProduct) {
    const Args args{"--scale", "2,1,0.5",          "--rotate", "0,0,1,30", "--translate",
                    "10,0,0",  "--then",           "--rotate", "1,0,0,90", "--then",
                    "--quat",  "0.9,0.1,-0.3,0.2", "--scale",  "1,3,1"};
    auto c = chainOf(args);
    ASSERT_TRUE(c.ok()) << c.error().message;
    const glm::dmat4 first = translateM(10, 0, 0) * rotateM(30, 0, 0, 1) * scaleM(2, 1, 0.5);
    const glm::dmat4 second = rotateM(90, 1, 0, 0);
    const glm::dmat4 third =
        glm::mat4_cast(glm::normalize(quatWXYZ(0.9, 0.1, -0.3, 0.2))) * scaleM(1, 3, 1);
    const glm::dmat4 want = third * second * first;
    auto t = resolve(*c);
    ASSERT_TRUE(t.ok());
    EXPECT_LE(test::maxAbsDiff(test::oracleMatrix(*t), want), 1e-13);

    c->invert = true;
    auto inv = resolve(*c);
    ASSERT_TRUE(inv.ok());
    EXPECT_LE(test::maxAbsDiff(test::oracleMatrix(*inv), glm::inverse(want)), 1e-13);
}

TEST(cli_options, InvertAnywhereInvertsTheWholeChain) {
    for (const Args& args : {Args{"--invert", "--translate", "1,2,3", "--then", "--scale", "2"},
                             Args{"--translate", "1,2,3", "--then", "--invert", "--scale", "2"},
                             Args{"--translate", "1,2,3", "--then", "--scale", "2", "--invert"}}) {
        auto c = chainOf(args);
        ASSERT_TRUE(c.ok()) << c.error().message;
        EXPECT_TRUE(c->invert);
        EXPECT_EQ(c->steps.size(), 2u);
        auto t = resolve(*c);
        ASSERT_TRUE(t.ok());
        const Vec3<double> p = *t * Vec3<double>(4, 6, 8);  // (4,6,8) / 2 - (1,2,3)
        EXPECT_NEAR(p.x, 1.0, 1e-15);
        EXPECT_NEAR(p.y, 1.0, 1e-15);
        EXPECT_NEAR(p.z, 1.0, 1e-15);
    }
}

TEST(cli_options, NoOptionsIsTheIdentity) {
    auto c = chainOf({});
    ASSERT_TRUE(c.ok());
    EXPECT_TRUE(c->steps.empty());
    auto t = resolve(*c);
    ASSERT_TRUE(t.ok());
    expectSame(*t, VQMd());
    c->invert = true;
    ASSERT_TRUE(resolve(*c).ok());
}

TEST(cli_options, OtherArgumentsAreLeftToTheCommand) {
    TransformOptionParser p;
    const Args args{"--summary", "--translate", "1,2,3", "--precision", "float"};
    std::size_t i = 0;
    auto m = p.consume(args, i);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(*m, Matched::no);
    EXPECT_EQ(i, 0u);
    i = 1;
    m = p.consume(args, i);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(*m, Matched::yes);
    EXPECT_EQ(i, 3u);
    m = p.consume(args, i);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(*m, Matched::no);
}

// ---------------------------------------------------------------------------------------------
// Errors: every one names the option; all are usage errors (exit 2) except resolve()'s.

TEST(cli_options, BadNumbers) {
    EXPECT_NE(errorOf({"--translate", "1,2"}).find("expected three numbers, got two"),
              std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,2,3,4"}).find("got four"), std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,,3"}).find("empty number"), std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,2,3,"}).find("ends with a comma"), std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,x,3"}).find("'x' is not a number"), std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,2,0x10"}).find("'0x10' is not a number"),
              std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,2,nan"}).find("'nan' is not a finite number"),
              std::string::npos);
    EXPECT_NE(errorOf({"--scale", "inf"}).find("not a finite number"), std::string::npos);
    EXPECT_NE(errorOf({"--translate", "1,2,1e999"}).find("out of range"), std::string::npos);
    EXPECT_NE(errorOf({"--translate="}).find("empty value"), std::string::npos);
    EXPECT_NE(errorOf({"--translate", "++1,2,3"}).find("not a number"), std::string::npos);
    EXPECT_NE(errorOf({"--scale", "1,2"}).find("one number (uniform) or three"), std::string::npos);
    EXPECT_NE(errorOf({"--rotate", "0,0,1"}).find("expected four numbers"), std::string::npos);
    EXPECT_NE(errorOf({"--quat", "1,0,0"}).find("expected four numbers"), std::string::npos);
    for (const auto& e : {errorOf({"--translate", "1,2"}), errorOf({"--rotate", "0,0,1"})})
        EXPECT_EQ(e.rfind("--", 0), 0u) << e;  // names the option first
}

TEST(cli_options, MissingValues) {
    EXPECT_EQ(errorOf({"--translate"}), "--translate needs a value");
    EXPECT_NE(errorOf({"--scale", "--then"}).find("needs a value, got the option '--then'"),
              std::string::npos);
    EXPECT_NE(errorOf({"--matrix", "1,2,3"}).find("expected 16 numbers"), std::string::npos);
    EXPECT_NE(errorOf({"--matrix", "1", "0", "0", "--translate", "1,2,3"}).find("got three"),
              std::string::npos);
    EXPECT_NE(errorOf({"--matrix", "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1,7"}).find("got 17"),
              std::string::npos);
    // A negative number is a value, not an option.
    EXPECT_EQ(only({"--translate", "-1,-2,-3"}).v(), Vec3<double>(-1, -2, -3));
    EXPECT_EQ(only({"--scale", "-.5"}).M(), Mat3<double>(-0.5));
}

TEST(cli_options, BadRotations) {
    EXPECT_NE(errorOf({"--quat", "0,0,0,0"}).find("quaternion is zero"), std::string::npos);
    EXPECT_NE(errorOf({"--quat", "0,-0,0,0"}).find("quaternion is zero"), std::string::npos);
    EXPECT_NE(errorOf({"--rotate", "0,0,0,90"}).find("axis is zero"), std::string::npos);
    // Tiny but non-zero is a direction.
    EXPECT_NEAR(glm::length(only({"--quat", "1e-300,0,0,0"}).q()), 1.0, 1e-15);
}

TEST(cli_options, ProjectiveMatrixIsRefused) {
    EXPECT_NE(errorOf({"--matrix", "1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1"}).find("projective"),
              std::string::npos);
    EXPECT_NE(errorOf({"--matrix", "1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,2"}).find("projective"),
              std::string::npos);
}

TEST(cli_options, SameKindTwiceInOneTransform) {
    EXPECT_NE(
        errorOf({"--translate", "1,2,3", "--translate", "1,2,3"}).find("already has a translation"),
        std::string::npos);
    EXPECT_NE(errorOf({"--scale", "2", "--scale=1,2,3"}).find("already has a scale"),
              std::string::npos);
    EXPECT_NE(errorOf({"--rotate", "0,0,1,9", "--rotate", "0,0,1,9"})
                  .find("already has a rotation from --rotate"),
              std::string::npos);
    EXPECT_NE(errorOf({"--rotate", "0,0,1,9", "--quat", "1,0,0,0"})
                  .find("already has a rotation from --rotate"),
              std::string::npos);
    EXPECT_NE(errorOf({"--quat", "1,0,0,0", "--rotate", "0,0,1,9"}).find("from --quat"),
              std::string::npos);
    const std::string m = "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1";
    EXPECT_NE(errorOf({"--matrix", m, "--scale", "2"}).find("stands alone"), std::string::npos);
    EXPECT_NE(errorOf({"--scale", "2", "--matrix", m}).find("stands alone"), std::string::npos);
    EXPECT_NE(errorOf({"--matrix", m, "--matrix", m}).find("already has a matrix"),
              std::string::npos);
    // The message says which transform of the chain.
    EXPECT_NE(
        errorOf({"--scale", "2", "--then", "--scale", "2", "--scale", "3"}).find("transform 2"),
        std::string::npos);
    // The same kinds in different transforms are fine.
    auto c = chainOf({"--scale", "2", "--then", "--scale", "3", "--then", "--matrix", m, "--then",
                      "--matrix", m});
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->steps.size(), 4u);
}

TEST(cli_options, ThenNeedsTransformsOnBothSides) {
    EXPECT_NE(errorOf({"--then", "--scale", "2"}).find("needs a transform before it"),
              std::string::npos);
    EXPECT_NE(errorOf({"--scale", "2", "--then"}).find("must be followed by a transform"),
              std::string::npos);
    EXPECT_NE(errorOf({"--scale", "2", "--then", "--then", "--scale", "2"})
                  .find("follows an empty transform"),
              std::string::npos);
    EXPECT_NE(errorOf({"--scale", "2", "--then", "--invert"}).find("must be followed"),
              std::string::npos);
    EXPECT_EQ(errorOf({"--then=1"}), "--then takes no value");
}

TEST(cli_options, InvertTwiceOrWithAValue) {
    EXPECT_NE(errorOf({"--invert", "--scale", "2", "--invert"}).find("--invert given twice"),
              std::string::npos);
    EXPECT_EQ(errorOf({"--invert=yes"}), "--invert takes no value");
}

TEST(cli_options, UnknownArguments) {
    EXPECT_EQ(errorOf({"--translation", "1,2,3"}), "unknown option '--translation'");
    EXPECT_EQ(errorOf({"1,2,3"}), "unexpected argument '1,2,3'");
    // Control characters in a message are escaped, long text is cut.
    EXPECT_EQ(errorOf({"--x\x01\ty"}), "unknown option '--x\\x01\\ty'");
    EXPECT_LT(errorOf({"--" + std::string(500, 'a')}).size(), 80u);
}

TEST(cli_options, ResolveFailsOnSingularInvertAndOverflow) {
    for (const Args& args : {Args{"--scale", "1,0,1", "--invert"}, Args{"--scale", "0", "--invert"},
                             Args{"--matrix", "1,0,0,0, 0,1,0,0, 0,0,0,0, 0,0,0,1", "--invert"},
                             Args{"--scale", "1", "--then", "--scale", "1e-200", "--then",
                                  "--scale", "1e-200", "--invert"}}) {
        auto c = chainOf(args);
        ASSERT_TRUE(c.ok()) << c.error().message;  // parsing succeeds: it is a data failure
        auto t = resolve(*c);
        ASSERT_FALSE(t.ok());
        EXPECT_NE(t.error().message.find("cannot --invert the chain"), std::string::npos)
            << t.error().message;
    }
    auto big = chainOf({"--scale", "1e200", "--then", "--scale", "1e200"});
    ASSERT_TRUE(big.ok());
    auto t = resolve(*big);
    ASSERT_FALSE(t.ok());
    EXPECT_NE(t.error().message.find("overflows"), std::string::npos);
}

TEST(cli_options, HelpDescribesEveryOption) {
    for (const char* option : {"--translate", "--rotate", "--quat", "--scale", "--matrix", "--then",
                               "--invert", "--option=VALUE"})
        EXPECT_NE(transformOptionsHelp().find(option), std::string_view::npos) << option;
    for (const char* text : {"--precision", "--summary", "Example", "Exit status", "'#'"})
        EXPECT_NE(applyHelp().find(text), std::string_view::npos) << text;
    EXPECT_NE(vqmHelp().find("apply"), std::string_view::npos);
}

// ---------------------------------------------------------------------------------------------
// vqm apply's own options.

TEST(cli_apply_options, PrecisionSummaryHelp) {
    auto o = parseApplyOptions(Args{});
    ASSERT_TRUE(o.ok());
    EXPECT_EQ(o->precision, Precision::float64);
    EXPECT_FALSE(o->summary);
    EXPECT_FALSE(o->help);

    o = parseApplyOptions(Args{"--precision", "float", "--scale", "2", "--summary"});
    ASSERT_TRUE(o.ok()) << o.error().message;
    EXPECT_EQ(o->precision, Precision::float32);
    EXPECT_TRUE(o->summary);
    EXPECT_EQ(o->chain.steps.size(), 1u);

    o = parseApplyOptions(
        Args{"--scale", "2", "--then", "--precision=double", "--translate", "1,2,3"});
    ASSERT_TRUE(o.ok()) << o.error().message;
    EXPECT_EQ(o->precision, Precision::float64);
    EXPECT_EQ(o->chain.steps.size(), 2u);

    for (const char* h : {"-h", "--help"}) {
        o = parseApplyOptions(Args{"--scale", "2", h});
        ASSERT_TRUE(o.ok());
        EXPECT_TRUE(o->help);
    }
}

TEST(cli_apply_options, Errors) {
    const auto err = [](const Args& args) {
        auto o = parseApplyOptions(args);
        EXPECT_FALSE(o.ok());
        return o.ok() ? std::string() : o.error().message;
    };
    EXPECT_EQ(err({"--precision", "half"}), "--precision: 'half' is not float or double");
    EXPECT_EQ(err({"--precision"}), "--precision needs a value: float or double");
    EXPECT_EQ(err({"--precision=float", "--precision=double"}), "--precision given twice");
    EXPECT_EQ(err({"--summary=1"}), "--summary takes no value");
    EXPECT_EQ(err({"--summary", "--summary"}), "--summary given twice");
    EXPECT_NE(err({"--devices", "gpu"}).find("unknown option '--devices'"), std::string::npos);
    EXPECT_EQ(err({"--device", "gpu", "--device=cpu"}), "--device given twice");
    EXPECT_NE(err({"points.xyz"}).find("unexpected argument 'points.xyz'"), std::string::npos);
    EXPECT_NE(err({"--scale", "2", "--then"}).find("--then must be followed"), std::string::npos);
}

TEST(cli_apply_options, FloatOverflowIsAFailure) {
    TransformChain chain;
    chain.steps.push_back(
        VQMd::fromVQS(Vec3<double>(0.0), quatWXYZ(1.0, 0.0, 0.0, 0.0), 1e300).value());
    EXPECT_TRUE(resolveForApply(chain, Precision::float64).ok());
    auto r = resolveForApply(chain, Precision::float32);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("overflows float precision"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Point text, through temporary files.

template <typename T>
std::vector<T> readAll(std::string_view text, std::size_t block, std::size_t batch,
                       std::optional<Error>* err, std::size_t* calls = nullptr) {
    TempFile in(text);
    PointTextReader<T> reader(in.fd(), block);
    std::vector<T> all, xyz(3 * batch);
    std::size_t n = 0, c = 0;
    do {
        n = reader.read(xyz);
        ++c;
        all.insert(all.end(), xyz.begin(), xyz.begin() + static_cast<std::ptrdiff_t>(3 * n));
    } while (n == batch && c < 100000);
    if (err) *err = reader.error();
    if (calls) *calls = c;
    return all;
}

TEST(cli_point_text, SkipsBlankAndCommentLines) {
    const std::string text =
        "# header\n\n1 2 3\n  \t\r\n   # indented comment\n\t-4\t5.5  6e1 \r\n7 8 9";
    for (std::size_t block : {64, 100, 4096})
        for (std::size_t batch : {1, 2, 3, 1000}) {
            std::optional<Error> err;
            const auto got = readAll<double>(text, block, batch, &err);
            EXPECT_FALSE(err) << err->message;
            EXPECT_EQ(got, (std::vector<double>{1, 2, 3, -4, 5.5, 60, 7, 8, 9}))
                << block << " " << batch;
        }
}

TEST(cli_point_text, BadLinesNameTheirLine) {
    struct Case {
        std::string text;
        std::string message;
        std::size_t pointsBefore;
    };
    const std::vector<Case> cases{
        {"1 2 3\n# c\nabc 1 2\n", "line 3: 'abc' is not a number", 1},
        {"1 2 3\n4 5\n", "line 2: expected 3 numbers (x y z), found 2", 1},
        {"1 2 3 4\n", "line 1: expected 3 numbers (x y z), found 4", 0},
        {"\n\n1 2 3 x\n", "line 3: expected 3 numbers (x y z), found 4", 0},
        {"1,2,3\n", "line 1: '1,2,3' is not a number (separate x y z by spaces, not commas)", 0},
        {"1 2 3\n1 2 3\n1 2 1e999", "line 3: '1e999' is out of range for double precision", 2},
        {"1 2 3\n1 2 0x10\n", "line 2: '0x10' is not a number", 1},
        {"1 2 3\n1 2 3\n1 \x01 3\n", "line 3: '\\x01' is not a number", 2},
        {std::string("1 2 3\n1 2 \0\n", 12), "line 2: '\\x00' is not a number", 1},
        {"1 2 3\n1 2 3\n1 2 3\n1 2 3\n" + std::string(100, ' ') + "1 2 3\n",
         "line 5: longer than 64 bytes; expected x y z", 4},
    };
    for (const Case& c : cases)
        for (std::size_t batch : {1, 3, 100}) {
            std::optional<Error> err;
            const auto got = readAll<double>(c.text, 64, batch, &err);
            ASSERT_TRUE(err.has_value()) << c.message;
            EXPECT_EQ(err->code, Errc::parse);
            EXPECT_EQ(err->message, c.message);
            EXPECT_EQ(got.size(), 3 * c.pointsBefore) << c.message;
        }
}

TEST(cli_point_text, FloatRangeAndUnderflow) {
    std::optional<Error> err;
    readAll<float>("1 2 1e39\n", 4096, 10, &err);
    ASSERT_TRUE(err);
    EXPECT_EQ(err->message,
              "line 1: '1e39' is out of range for float precision (try --precision double)");
    // Too small rounds to signed zero, as strtod does; subnormals stay.
    auto f = readAll<float>("1e-50 -1e-50 1e-40\n", 4096, 10, &err);
    EXPECT_FALSE(err);
    ASSERT_EQ(f.size(), 3u);
    EXPECT_EQ(f[0], 0.0f);
    EXPECT_TRUE(std::signbit(f[1]));
    EXPECT_GT(f[2], 0.0f);
    auto d = readAll<double>("1e-400 +2 -0\n", 4096, 10, &err);
    EXPECT_FALSE(err);
    EXPECT_EQ(d, (std::vector<double>{0.0, 2.0, -0.0}));
    // inf and nan are numbers.
    d = readAll<double>("inf -inf nan\n", 4096, 10, &err);
    EXPECT_FALSE(err);
    ASSERT_EQ(d.size(), 3u);
    EXPECT_TRUE(std::isinf(d[0]) && d[0] > 0);
    EXPECT_TRUE(std::isinf(d[1]) && d[1] < 0);
    EXPECT_TRUE(std::isnan(d[2]));
}

TEST(cli_point_text, EmptyInput) {
    for (const char* text : {"", "\n", "# only a comment", "\n\n  \n"}) {
        std::optional<Error> err;
        std::size_t calls = 0;
        EXPECT_TRUE(readAll<double>(text, 64, 10, &err, &calls).empty());
        EXPECT_FALSE(err);
        EXPECT_EQ(calls, 1u);
    }
}

TEST(cli_point_text, ReadErrorIsIo) {
    PointTextReader<double> reader(-1, 64);
    std::vector<double> xyz(3);
    EXPECT_EQ(reader.read(xyz), 0u);
    ASSERT_TRUE(reader.error());
    EXPECT_EQ(reader.error()->code, Errc::io);
}

template <typename T>
void expectShortestRoundTrip(std::uint64_t seed) {
    test::Random rng(seed);
    std::vector<T> values;
    for (int i = 0; i < 3000; ++i) {
        const double mag = std::pow(10.0, rng.uniform(-30.0, 30.0));
        values.push_back(static_cast<T>(rng.uniform(-1.0, 1.0) * mag));
    }
    values.insert(values.end(),
                  {T(0), T(-0.0), T(1), T(0.1), T(1e-7), std::numeric_limits<T>::max(),
                   std::numeric_limits<T>::denorm_min(), -std::numeric_limits<T>::min()});
    while (values.size() % 3) values.push_back(T(0.5));
    TempFile out;
    PointTextWriter writer(out.fd(), 200);  // small: flushes many times
    ASSERT_TRUE(writer.write(std::span<const T>(values)).ok());
    ASSERT_TRUE(writer.flush().ok());
    const std::string text = out.contents();
    EXPECT_EQ(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')),
              values.size() / 3);
    std::optional<Error> err;
    const auto back = readAll<T>(text, 4096, 100, &err);
    EXPECT_FALSE(err);
    ASSERT_EQ(back.size(), values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
        EXPECT_EQ(back[i], values[i]) << i;
        EXPECT_EQ(std::signbit(back[i]), std::signbit(values[i])) << i;
    }
    // Significant digits: never more than 9 (float) or 17 (double).
    std::size_t maxDigits = 0;
    for (std::size_t pos = 0; pos < text.size();) {
        std::size_t end = text.find_first_of(" \n", pos);
        // The mantissa's digits without leading and trailing zeros ("1.5e+20" and
        // "150000000000000000000" both have two).
        std::string mantissa;
        for (std::size_t k = pos; k < end && text[k] != 'e'; ++k)
            if (text[k] >= '0' && text[k] <= '9') mantissa += text[k];
        const std::size_t first = mantissa.find_first_not_of('0');
        const std::size_t digits =
            first == std::string::npos ? 0 : mantissa.find_last_not_of('0') - first + 1;
        maxDigits = std::max(maxDigits, digits);
        pos = end + 1;
    }
    EXPECT_LE(maxDigits, sizeof(T) == 4 ? 9u : 17u);
    EXPECT_GE(maxDigits, sizeof(T) == 4 ? 8u : 16u);
}

TEST(cli_point_text, ShortestFormReadsBackExactly) {
    expectShortestRoundTrip<float>(11);
    expectShortestRoundTrip<double>(12);
    TempFile out;
    PointTextWriter writer(out.fd());
    const std::vector<double> xyz{1.0, 0.5, 0.1 + 0.2};
    ASSERT_TRUE(writer.write(std::span<const double>(xyz)).ok());
    const std::vector<double> large{1.7976931348623157e21, 12345678901234567.0, 1e17};
    ASSERT_TRUE(writer.write(std::span<const double>(large)).ok());
    const std::vector<float> largeFloat{1234567808.0f, 123456792.0f, -1e9f};
    ASSERT_TRUE(writer.write(std::span<const float>(largeFloat)).ok());
    ASSERT_TRUE(writer.flush().ok());
    EXPECT_EQ(out.contents(),
              "1 0.5 0.30000000000000004\n"
              "1.7976931348623157e+21 12345678901234568 1e+17\n"
              "1.2345678e+09 123456792 -1e+09\n");
}

TEST(cli_point_text, WriteErrorIsIoAndSticks) {
    PointTextWriter writer(-1, 64);
    const std::vector<double> xyz(300, 1.0);
    const Status s = writer.write(std::span<const double>(xyz));
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.error().code, Errc::io);
    EXPECT_FALSE(writer.flush().ok());
}

// ---------------------------------------------------------------------------------------------
// The commands in process: exit codes, streams, and the engine seam.

// One "vqm: ..." line.
void expectOneErrorLine(const ToolRun& r) {
    EXPECT_EQ(r.err.rfind("vqm: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.back(), '\n');
}

TEST(cli_run, ExitCodeClasses) {
    struct Case {
        Args args;
        std::string input;
        ExitCode code;
    };
    const std::vector<Case> cases{
        {{"apply", "--translate", "1,2,3"}, "1 2 3\n", ExitCode::success},
        {{"apply", "--scale", "0"}, "1 2 3\n", ExitCode::success},  // singular forward is fine
        {{"apply", "--translate", "1,2,3"}, "1 2\n", ExitCode::failure},
        {{"apply", "--scale", "1,0,1", "--invert"}, "1 2 3\n", ExitCode::failure},
        {{"apply", "--precision", "float", "--scale", "1e300"}, "1 2 3\n", ExitCode::failure},
        {{"apply", "--quat", "0,0,0,0"}, "1 2 3\n", ExitCode::usage},
        {{"apply", "--quat", "nan,0,0,1"}, "1 2 3\n", ExitCode::usage},
        {{"apply", "--matrix", "1,0,0,0,0,1,0,0,0,0,1,0,1,0,0,1"}, "1 2 3\n", ExitCode::usage},
        {{"apply", "--bogus"}, "", ExitCode::usage},
        {{"apply", "--translate", "1,2"}, "", ExitCode::usage},
        {{}, "", ExitCode::usage},
        {{"transform"}, "", ExitCode::usage},
        {{"--bogus"}, "", ExitCode::usage},
    };
    for (const Case& c : cases) {
        const ToolRun r = runTool(c.args, c.input);
        std::string name;
        for (auto a : c.args) name += std::string(a) + " ";
        EXPECT_EQ(static_cast<int>(r.code), static_cast<int>(c.code)) << name << r.err;
        if (c.code == ExitCode::success) {
            EXPECT_EQ(r.err, "") << name;
        } else {
            expectOneErrorLine(r);
        }
        if (c.code == ExitCode::usage) {
            EXPECT_EQ(r.out, "") << name;
        }
    }
}

TEST(cli_run, HelpAndVersion) {
    for (const Args& args : {Args{"--help"}, Args{"-h"}, Args{"help"}, Args{"apply", "--help"},
                             Args{"help", "apply"}, Args{"apply", "--scale", "2", "-h"}}) {
        const ToolRun r = runTool(args, "");
        EXPECT_EQ(r.code, ExitCode::success);
        EXPECT_EQ(r.err, "");
        EXPECT_NE(r.out.find("--then"), std::string::npos);
        EXPECT_NE(r.out.find("Example"), std::string::npos);
    }
    const ToolRun v = runTool({"--version"}, "");
    EXPECT_EQ(v.code, ExitCode::success);
    EXPECT_EQ(v.out, "vqm " + std::string(vqmVersion()) + "\n");
}

TEST(cli_run, PointsBeforeABadLineAreWrittenWhole) {
    const ToolRun r = runTool({"apply", "--translate", "1,1,1"}, "0 0 0\n1 1 1\n# c\n2 2\n3 3 3\n");
    EXPECT_EQ(r.code, ExitCode::failure);
    EXPECT_EQ(r.out, "1 1 1\n2 2 2\n");
    EXPECT_EQ(r.err, "vqm: line 4: expected 3 numbers (x y z), found 2\n");
}

TEST(cli_run, Summary) {
    const ToolRun r = runTool({"apply", "--summary", "--precision", "float", "--device", "cpu"},
                              "1 2 3\n4 5 6\n");
    EXPECT_EQ(r.code, ExitCode::success);
    EXPECT_EQ(r.out, "1 2 3\n4 5 6\n");
    EXPECT_EQ(r.err.rfind("vqm: summary: 2 points, float precision, cpu native (", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(" threads, "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("million points/s, overall "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("million points/s\n"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
}

std::string randomPoints(std::size_t n, std::uint64_t seed) {
    test::Random rng(seed);
    std::string s;
    char buf[128];
    for (std::size_t i = 0; i < n; ++i) {
        const auto p = rng.vec(-50.0, 50.0);
        s.append(buf, static_cast<std::size_t>(
                          std::snprintf(buf, sizeof buf, "%.9g\t%.9g %.9g\n", p.x, p.y, p.z)));
        if (i % 17 == 0) s += "# comment\n\n";
    }
    return s;
}

ToolRun runApplyWith(const ApplyOptions& o, PointEngine& engine, std::string_view input) {
    TempFile in(input), out, err;
    auto chain = resolveForApply(o.chain, o.precision);
    EXPECT_TRUE(chain.ok());
    const ExitCode code = runApply(o, *chain, engine, StreamFds{in.fd(), out.fd(), err.fd()});
    return {code, out.contents(), err.contents()};
}

TEST(cli_run, BatchAndBlockSizesDoNotChangeTheOutput) {
    const std::string input = randomPoints(500, 5);
    auto base = parseApplyOptions(
        Args{"--scale", "2,1,3", "--rotate", "1,1,0,33", "--then", "--translate", "1,2,3"});
    ASSERT_TRUE(base.ok());
    const auto cpu = makeCpuReferenceEngine();
    for (Precision precision : {Precision::float32, Precision::float64}) {
        ApplyOptions o = *base;
        o.precision = precision;
        const ToolRun want = runApplyWith(o, *cpu, input);
        ASSERT_EQ(want.code, ExitCode::success);
        EXPECT_EQ(std::count(want.out.begin(), want.out.end(), '\n'), 500);
        for (std::size_t batch : {1, 2, 7, 499, 500, 501})
            for (std::size_t block : {64, 333, 4096}) {
                o.batchPoints = batch;
                o.readBlockBytes = block;
                const ToolRun r = runApplyWith(o, *cpu, input);
                EXPECT_EQ(r.code, ExitCode::success);
                EXPECT_EQ(r.out, want.out) << batch << " " << block;
            }
    }
}

// A stand-in for a device engine: it sees every batch, and can fail.
class RecordingEngine final : public TypedPointEngine<RecordingEngine> {
  public:
    std::size_t failAtBatch = static_cast<std::size_t>(-1);
    std::vector<std::size_t> batches;

    std::string_view name() const override { return "test engine"; }

    template <typename T>
    Status run(const BasicVQM<T>& t, std::span<T> xyz) {
        if (batches.size() == failAtBatch) return makeError(Errc::device, "device lost");
        batches.push_back(xyz.size() / 3);
        for (std::size_t i = 0; i < xyz.size(); i += 3) {
            const Vec3<T> p = t * Vec3<T>(xyz[i], xyz[i + 1], xyz[i + 2]);
            xyz[i] = p.x;
            xyz[i + 1] = p.y;
            xyz[i + 2] = p.z;
        }
        return {};
    }
};

TEST(cli_run, EngineSeam) {
    auto o = parseApplyOptions(Args{"--translate", "1,0,0", "--summary"});
    ASSERT_TRUE(o.ok());
    o->batchPoints = 4;
    RecordingEngine engine;
    const ToolRun r =
        runApplyWith(*o, engine, "0 0 0\n1 1 1\n2 2 2\n3 3 3\n4 4 4\n5 5 5\n6 6 6\n7 7 7\n8 8 8\n");
    EXPECT_EQ(r.code, ExitCode::success);
    EXPECT_EQ(engine.batches, (std::vector<std::size_t>{4, 4, 1}));
    EXPECT_EQ(r.out.substr(0, 12), "1 0 0\n2 1 1\n");
    EXPECT_NE(r.err.find("test engine"), std::string::npos);

    RecordingEngine failing;
    failing.failAtBatch = 1;
    const ToolRun f = runApplyWith(*o, failing, "0 0 0\n1 1 1\n2 2 2\n3 3 3\n4 4 4\n");
    EXPECT_EQ(f.code, ExitCode::failure);
    EXPECT_EQ(f.err, "vqm: test engine: device lost\n");
    EXPECT_EQ(f.out, "1 0 0\n2 1 1\n3 2 2\n4 3 3\n");
}

}  // namespace
}  // namespace vqm::cli
