#include "transform_options.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "number_text.hpp"
#include "option_table.hpp"

namespace vqm::cli {
namespace {

bool isSpace(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

std::string quoted(std::string_view text) {
    return "'" + printable(text) + "'";
}

// Splits "--name=value" into name and value; `hasValue` is false without '='.
struct OptionText {
    std::string_view name;
    std::string_view value;
    bool hasValue = false;
};
OptionText splitOption(std::string_view arg) {
    const std::size_t eq = arg.find('=');
    if (eq == std::string_view::npos) return {arg, {}, false};
    return {arg.substr(0, eq), arg.substr(eq + 1), true};
}

// Appends the numbers of one argument ("1,2,3", "1 2 3" or "4") to `out`.
Status appendNumbers(std::string_view text, std::vector<double>& out, std::string_view option) {
    const char* p = text.data();
    const char* const end = p + text.size();
    auto skipSpace = [&] {
        while (p != end && isSpace(*p)) ++p;
    };
    skipSpace();
    if (p == end)
        return usage(std::string(option) + ": expected numbers, got " +
                     (text.empty() ? std::string("an empty value") : quoted(text)));
    while (true) {
        const char* tokenEnd = p;
        while (tokenEnd != end && *tokenEnd != ',' && !isSpace(*tokenEnd)) ++tokenEnd;
        const std::string_view token(p, static_cast<std::size_t>(tokenEnd - p));
        if (token.empty()) return usage(std::string(option) + ": empty number in " + quoted(text));
        double value = 0.0;
        switch (parseNumber(token.data(), token.data() + token.size(), value)) {
            case NumberParse::ok:
                break;
            case NumberParse::out_of_range:
                return usage(std::string(option) + ": " + quoted(token) + " is out of range");
            case NumberParse::invalid:
                return usage(std::string(option) + ": " + quoted(token) + " is not a number");
        }
        if (!std::isfinite(value))
            return usage(std::string(option) + ": " + quoted(token) + " is not a finite number");
        out.push_back(value);
        p = tokenEnd;
        skipSpace();
        if (p == end) return {};
        if (*p == ',') {
            ++p;
            skipSpace();
            if (p == end)
                return usage(std::string(option) + ": " + quoted(text) + " ends with a comma");
        }
    }
}

std::string countWord(std::size_t n) {
    static constexpr std::array<const char*, 5> words{"no", "one", "two", "three", "four"};
    return n < words.size() ? words[n] : std::to_string(n);
}

// Quaternion period: 720 degrees is the identity quaternion, so reducing first is exact.
double degreesToRadians(double degrees) {
    return glm::radians(std::fmod(degrees, 720.0));
}

bool finiteVQM(const VQMd& t) {
    const Mat4<double> m = t.toMatrix();
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 3; ++r)
            if (!std::isfinite(m[c][r])) return false;
    return std::isfinite(t.q().w) && std::isfinite(t.q().x) && std::isfinite(t.q().y) &&
           std::isfinite(t.q().z);
}

}  // namespace

std::string printable(std::string_view text, std::size_t maxLength) {
    std::string out;
    const bool cut = text.size() > maxLength;
    if (cut) text = text.substr(0, maxLength);
    for (const char ch : text) {
        const auto c = static_cast<unsigned char>(ch);
        if (c == '\t') {
            out += "\\t";
        } else if (c < 0x20 || c == 0x7f) {
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02x", c);
            out += hex;
        } else {
            out += ch;
        }
    }
    if (cut) out += "...";
    return out;
}

Result<std::vector<double>> parseNumberList(std::string_view text, std::size_t count,
                                            std::string_view option) {
    std::vector<double> values;
    if (auto s = appendNumbers(text, values, option); !s) return s.error();
    if (values.size() != count)
        return usage(std::string(option) + ": expected " + countWord(count) + " numbers, got " +
                     countWord(values.size()) + " in " + quoted(text));
    return values;
}

Status TransformOptionParser::claim(bool& has, std::string_view option, std::string_view kind) {
    if (has) {
        const std::string where = "transform " + std::to_string(chain_.steps.size() + 1);
        return usage(std::string(option) + ": " + where + " already has " + std::string(kind) +
                     "; start another transform with --then");
    }
    if (group_.hasMatrix || (option == "--matrix" && !group_.empty()))
        return usage(std::string(option) +
                     ": --matrix stands alone in its transform; use --then to " +
                     "combine it with --translate, --rotate, --quat or --scale");
    has = true;
    thenPending_ = false;
    return {};
}

Status TransformOptionParser::consumeFlag(std::string_view name, bool hasValue) {
    if (hasValue) return usage(std::string(name) + " takes no value");
    if (name == "--invert") {
        if (invertSeen_) return usage("--invert given twice (it inverts the whole chain once)");
        invertSeen_ = true;
        return {};
    }
    if (group_.empty())
        return usage(chain_.steps.empty() && !thenPending_
                         ? std::string("--then needs a transform before it")
                         : std::string("--then follows an empty transform"));
    auto step = closeGroup();
    if (!step) return step.error();
    chain_.steps.push_back(*step);
    group_ = Group{};
    thenPending_ = true;
    return {};
}

Status TransformOptionParser::addTranslate(std::string_view value) {
    auto n = parseNumberList(value, 3, "--translate");
    if (!n) return n.error();
    if (auto s = claim(group_.hasTranslate, "--translate", "a translation"); !s) return s;
    group_.translate = Vec3<double>((*n)[0], (*n)[1], (*n)[2]);
    return {};
}

Status TransformOptionParser::addRotation(std::string_view name, std::string_view value) {
    auto n = parseNumberList(value, 4, name);
    if (!n) return n.error();
    const std::vector<double>& a = *n;
    Quat<double> q;
    if (name == "--rotate") {
        // vqm::quatAxisAngle takes glm::length(axis), which overflows for a huge axis (and
        // then returns a non-unit quaternion) and underflows for a tiny one; scaling the
        // axis by its largest component first keeps both exact directions usable.
        const double big = std::max({std::abs(a[0]), std::abs(a[1]), std::abs(a[2])});
        const Vec3<double> axis =
            big > 0.0 ? Vec3<double>(a[0], a[1], a[2]) / big : Vec3<double>(0.0);
        auto r = quatAxisAngle(axis, degreesToRadians(a[3]));
        if (!r) return usage("--rotate: " + r.error().message);
        q = *r;
    } else {
        // make() normalises q and refuses a zero one.
        auto t = VQMd::make(Vec3<double>(0.0), quatWXYZ(a[0], a[1], a[2], a[3]), Mat3<double>(1.0));
        if (!t) return usage("--quat: " + t.error().message);
        q = t->q();
    }
    if (group_.hasRotation)
        return usage(std::string(name) + ": transform " + std::to_string(chain_.steps.size() + 1) +
                     " already has a rotation from " + group_.rotationOption +
                     "; start another transform with --then");
    if (auto s = claim(group_.hasRotation, name, "a rotation"); !s) return s;
    group_.rotation = q;
    group_.rotationOption = std::string(name);
    return {};
}

Status TransformOptionParser::addScale(std::string_view value) {
    std::vector<double> n;
    if (auto s = appendNumbers(value, n, "--scale"); !s) return s;
    if (n.size() != 1 && n.size() != 3)
        return usage("--scale: expected one number (uniform) or three (SX,SY,SZ), got " +
                     countWord(n.size()) + " in " + quoted(value));
    if (auto s = claim(group_.hasScale, "--scale", "a scale"); !s) return s;
    group_.scale = n.size() == 1 ? Vec3<double>(n[0]) : Vec3<double>(n[0], n[1], n[2]);
    return {};
}

// --matrix: 16 numbers, in one argument or spread over the following ones (next moves past
// them).
Status TransformOptionParser::addMatrix(std::string_view value,
                                        std::span<const std::string_view> args, std::size_t& next) {
    std::vector<double> n;
    if (auto s = appendNumbers(value, n, "--matrix"); !s) return s;
    while (n.size() < 16 && next < args.size() && !looksLikeOption(args[next])) {
        if (auto s = appendNumbers(args[next++], n, "--matrix"); !s) return s;
    }
    if (n.size() != 16)
        return usage("--matrix: expected 16 numbers (a 4x4 row by row), got " +
                     countWord(n.size()));
    Mat4<double> m;
    for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) m[col][row] = n[static_cast<std::size_t>(row * 4 + col)];
    auto t = fromMatrix(m);
    if (!t) return usage("--matrix: " + t.error().message);
    if (auto s = claim(group_.hasMatrix, "--matrix", "a matrix"); !s) return s;
    group_.matrix = *t;
    return {};
}

Result<Matched> TransformOptionParser::consume(std::span<const std::string_view> args,
                                               std::size_t& i) {
    const OptionText opt = splitOption(args[i]);
    const std::string_view name = opt.name;
    const bool takesValue = name == "--translate" || name == "--rotate" || name == "--quat" ||
                            name == "--scale" || name == "--matrix";
    const bool isFlag = name == "--then" || name == "--invert";
    if (!takesValue && !isFlag) return Matched::no;
    if (isFlag) {
        ++i;
        if (auto s = consumeFlag(name, opt.hasValue); !s) return s.error();
        return Matched::yes;
    }
    // The value: after '=' or in the next argument.
    std::size_t next = i + 1;
    std::string_view value = opt.value;
    if (!opt.hasValue) {
        if (next >= args.size()) return usage(std::string(name) + " needs a value");
        value = args[next++];
        if (looksLikeOption(value))
            return usage(std::string(name) + " needs a value, got the option " + quoted(value));
    }
    const Status s = name == "--translate" ? addTranslate(value)
                     : name == "--scale"   ? addScale(value)
                     : name == "--matrix"  ? addMatrix(value, args, next)
                                           : addRotation(name, value);
    if (!s) return s.error();
    i = next;
    return Matched::yes;
}

Result<VQMd> TransformOptionParser::closeGroup() const {
    if (group_.hasMatrix) return group_.matrix;
    // Formula (1): T(r) = q (diag(s) r) q^-1 + v scales, then rotates, then translates.
    return VQMd::fromTRS(group_.translate, group_.rotation, group_.scale);
}

Result<TransformChain> TransformOptionParser::finish() {
    if (thenPending_) return usage("--then must be followed by a transform");
    if (!group_.empty()) {
        auto step = closeGroup();
        if (!step) return step.error();
        chain_.steps.push_back(*step);
        group_ = Group{};
    }
    chain_.invert = invertSeen_;
    return chain_;
}

Result<TransformChain> parseTransformChain(std::span<const std::string_view> args) {
    TransformOptionParser parser;
    for (std::size_t i = 0; i < args.size();) {
        auto m = parser.consume(args, i);
        if (!m) return m.error();
        if (*m == Matched::no) {
            if (looksLikeOption(args[i])) return usage("unknown option " + quoted(args[i]));
            return usage("unexpected argument " + quoted(args[i]));
        }
    }
    return parser.finish();
}

Result<VQMd> resolve(const TransformChain& chain) {
    VQMd total;
    for (const VQMd& step : chain.steps) total = compose(step, total);
    if (!finiteVQM(total))
        return makeError(Errc::non_finite,
                         "the chain overflows: its composed transform is not finite");
    if (!chain.invert) return total;
    auto inv = inverse(total);
    if (!inv)
        return makeError(inv.error().code, "cannot --invert the chain: " + inv.error().message);
    if (!finiteVQM(*inv))
        return makeError(Errc::non_finite, "cannot --invert the chain: its inverse is not finite");
    return *inv;
}

namespace {

constexpr OptionSpec chainRow(std::string_view name, std::string_view value,
                              std::string_view help) {
    return option(name, value, "", help);
}

// The chain's options as --help lists them (TransformOptionParser parses them: the chain is
// position-dependent, see transform_options.hpp); --scale has a row per form.
constexpr OptionSpec kChainOptions[] = {
    chainRow("--translate", "X,Y,Z", "translation v"),
    chainRow("--rotate", "AX,AY,AZ,DEG",
             "rotation by DEG degrees about the axis (AX,AY,AZ), which need not be\n"
             "unit but must not be zero"),
    chainRow("--quat", "W,X,Y,Z",
             "rotation by a quaternion, W first; normalised (zero is an error)"),
    chainRow("--scale", "S", "uniform scale"),
    chainRow("--scale", "SX,SY,SZ", "per-axis scale; zero or negative values are allowed"),
    chainRow("--matrix", "A00 ... A33",
             "an affine 4x4 matrix, 16 numbers row by row (the last row 0 0 0 1),\n"
             "as 16 arguments or one \"A00,A01,...,A33\"; decomposed into [v, q, M].\n"
             "It stands alone in its transform."),
    chainRow("--then", "", "starts the next transform: A --then B applies A first, then B"),
    chainRow("--invert", "", "inverts the whole chain (fails if its scale/shear M is singular)"),
};

}  // namespace

std::string_view transformOptionsHelp() {
    static const std::string text =
        "Transform options (one transform, or a chain of them joined by --then):\n" +
        formatOptions(kChainOptions, 25) +
        "Within one transform the parts apply as T(r) = q (M r) q^-1 + v: scale first, then "
        "rotate, then\n"
        "translate, whatever their order on the command line; each part may be given once per\n"
        "transform. Every option also takes the form --option=VALUE. Numbers are separated by "
        "commas.\n"
        "With no transform options the transform is the identity.\n";
    return text;
}

}  // namespace vqm::cli
