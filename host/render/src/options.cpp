#include "vqm/render/options.hpp"

#include <charconv>
#include <cmath>
#include <set>
#include <vector>

namespace vqm::render {

namespace {

Error bad(std::string_view option, std::string_view value, std::string_view why) {
    return makeError(Errc::invalid_argument, std::string(option) + ": bad value \"" +
                                                 std::string(value) + "\": " + std::string(why));
}

template <typename T>
bool parseNumber(std::string_view s, T& out) {
    if (s.empty()) return false;
    const char* end = s.data() + s.size();
    const auto [ptr, ec] = std::from_chars(s.data(), end, out);
    return ec == std::errc() && ptr == end;
}

Result<double> finiteNumber(std::string_view option, std::string_view value) {
    double d = 0.0;
    if (!parseNumber(value, d) || !std::isfinite(d))
        return bad(option, value, "not a finite number");
    return d;
}

Result<std::uint32_t> positiveCount(std::string_view option, std::string_view value) {
    std::uint32_t n = 0;
    if (!parseNumber(value, n) || n == 0) return bad(option, value, "not a whole number >= 1");
    return n;
}

}  // namespace

Result<ImageSize> parseSize(std::string_view value) {
    const auto x = value.find_first_of("xX");
    ImageSize size;
    if (x == std::string_view::npos || !parseNumber(value.substr(0, x), size.width) ||
        !parseNumber(value.substr(x + 1), size.height))
        return bad("--size", value, "expected WIDTHxHEIGHT, e.g. 512x512");
    CameraOptions o;
    o.size = size;
    if (auto s = o.validate(); !s) return s.error();
    return size;
}

Result<View> parseView(std::string_view value) {
    std::vector<double> v;
    std::string_view rest = value;
    while (true) {
        const auto comma = rest.find(',');
        double d = 0.0;
        if (!parseNumber(rest.substr(0, comma), d) || !std::isfinite(d))
            return bad("--view", value, "expected six finite numbers EX,EY,EZ,TX,TY,TZ");
        v.push_back(d);
        if (comma == std::string_view::npos) break;
        rest = rest.substr(comma + 1);
    }
    if (v.size() != 6) return bad("--view", value, "expected six numbers EX,EY,EZ,TX,TY,TZ");
    CameraOptions o;
    o.view = View{{v[0], v[1], v[2]}, {v[3], v[4], v[5]}};
    if (auto s = o.validate(); !s) return s.error();
    return *o.view;
}

Result<double> parseFov(std::string_view value) {
    auto d = finiteNumber("--fov", value);
    if (!d) return d.error();
    CameraOptions o;
    o.fovDegrees = *d;
    if (auto s = o.validate(); !s) return s.error();
    return *d;
}

namespace {

// Applies one option with a value to `a`.
Status applyOption(RenderArguments& a, std::string_view name, std::string_view value) {
    auto set = [](auto result, auto& field) -> Status {
        if (!result) return result.error();
        field = *result;
        return {};
    };
    if (name == "--animation") {
        if (value.empty()) return bad(name, value, "empty");
        a.animation = std::string(value);
        return {};
    }
    if (name == "--time") return set(finiteNumber(name, value), a.time);
    if (name == "--time-step") return set(finiteNumber(name, value), a.timeStep);
    if (name == "--instances") return set(positiveCount(name, value), a.instances);
    if (name == "--frames") return set(positiveCount(name, value), a.frames);
    if (name == "--size") return set(parseSize(value), a.camera.size);
    if (name == "--fov") return set(parseFov(value), a.camera.fovDegrees);
    if (name == "--device") {
        if (value.empty()) return bad(name, value, "empty");
        a.device = std::string(value);
        return {};
    }
    auto view = parseView(value);  // name == "--view", the only one left
    if (!view) return view.error();
    a.camera.view = *view;
    return {};
}

const std::set<std::string_view> kValued = {"--animation", "--time",   "--time-step",
                                            "--instances", "--frames", "--size",
                                            "--fov",       "--view",   "--device"};

}  // namespace

Result<RenderArguments> parseRenderArguments(std::span<const std::string_view> args) {
    RenderArguments a;
    std::vector<std::string_view> positional;
    std::set<std::string_view> seen;
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string_view w = args[i];
        if (w.size() < 2 || w.substr(0, 2) != "--") {
            positional.push_back(w);
            continue;
        }
        if (w != "--loop" && !kValued.contains(w))
            return makeError(Errc::invalid_argument, "unknown option " + std::string(w));
        if (!seen.insert(w).second)
            return makeError(Errc::invalid_argument, std::string(w) + " given twice");
        if (w == "--loop") {
            a.loop = true;
            continue;
        }
        if (i + 1 == args.size())
            return makeError(Errc::invalid_argument, std::string(w) + " needs a value");
        if (auto s = applyOption(a, w, args[++i]); !s) return s.error();
    }
    if (positional.size() != 2)
        return makeError(Errc::invalid_argument, "expected MODEL OUT.png, got " +
                                                     std::to_string(positional.size()) +
                                                     " positional arguments");
    a.model = std::string(positional[0]);
    a.output = std::string(positional[1]);
    return a;
}

}  // namespace vqm::render
