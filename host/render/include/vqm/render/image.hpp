// An RGBA8 image in memory and as a PNG file (libpng, Debian libpng-dev).
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "vqm/result.hpp"

namespace vqm::render {

// width x height pixels, 4 bytes each (R, G, B, A; sRGB-unaware 8-bit values), rows top first:
// pixel (i, j) (column i, row j) starts at byte 4 * (j * width + i).
struct Image {
    std::uint32_t width = 0, height = 0;
    std::vector<std::uint8_t> rgba;

    std::uint8_t alpha(std::uint32_t i, std::uint32_t j) const {
        return rgba[4 * (std::size_t(j) * width + i) + 3];
    }
};

// Writes `image` as an 8-bit RGBA PNG (colour type 6, not interlaced), row 0 first. Needs
// rgba.size() == 4 * width * height and both sides > 0 (else Errc::invalid_argument). Errc::io
// when the file cannot be written (the message names it); a partial file may remain then.
Status writePng(const std::filesystem::path& file, const Image& image);

// Reads a PNG file into an RGBA8 image (grey, palette, 16-bit and alpha-less files converted:
// alpha 255 where the file has none). Errc::io (unreadable), Errc::parse (not a valid PNG).
Result<Image> readPng(const std::filesystem::path& file);

}  // namespace vqm::render
