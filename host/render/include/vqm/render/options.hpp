// The options of `vqm render MODEL OUT.png` as plain parsers, so that the command (a row of the
// CLI's table) and the example program share one reading of them. Option names are exact:
//   --animation NAME|INDEX  --time S  --loop  --instances K  --time-step S
//   --size WxH (default 512x512)  --view EX,EY,EZ,TX,TY,TZ  --fov DEG (default 40)
//   --frames F  --device auto|INDEX|NAME
// Every error is Errc::invalid_argument with one line that names the option.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "vqm/render/camera.hpp"
#include "vqm/result.hpp"

namespace vqm::render {

// "640x480" (decimal, 'x' or 'X'); each side checked as CameraOptions::validate does.
Result<ImageSize> parseSize(std::string_view value);
// Six comma-separated finite numbers EX,EY,EZ,TX,TY,TZ; checked as CameraOptions::validate.
Result<View> parseView(std::string_view value);
// A finite number of degrees in (0, 180).
Result<double> parseFov(std::string_view value);

struct RenderArguments {
    std::string model;            // MODEL (.gltf or .glb)
    std::string output;           // OUT.png
    std::string animation;        // --animation: a name or an index; empty: the first, if any
    double time = 0.0;            // --time S
    bool loop = false;            // --loop
    std::uint32_t instances = 1;  // --instances K (>= 1)
    double timeStep = 0.0;        // --time-step S: instance i is posed at time + i * step
    CameraOptions camera;         // --size, --view, --fov
    std::uint32_t frames = 1;     // --frames F (>= 1)
    std::string device = "auto";  // --device
};

// Reads `args` (the words after the command name): two positional words and the options above,
// each option once at most, a value as the next word. Errors: an unknown option, a missing or
// bad value, a repeated option, other than two positional words.
Result<RenderArguments> parseRenderArguments(std::span<const std::string_view> args);

}  // namespace vqm::render
