// libpng's simplified API (png_image): no setjmp/longjmp across C++ frames.
#include <png.h>

#include <cstdio>
#include <string>

#include "vqm/render/image.hpp"

namespace vqm::render {

Status writePng(const std::filesystem::path& file, const Image& image) {
    if (image.width == 0 || image.height == 0 ||
        image.rgba.size() != 4 * std::size_t(image.width) * image.height)
        return makeError(Errc::invalid_argument,
                         file.string() + ": an RGBA image needs 4 * width * height bytes");
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    png.width = image.width;
    png.height = image.height;
    png.format = PNG_FORMAT_RGBA;  // 8-bit RGBA, colour type 6
    if (png_image_write_to_file(&png, file.c_str(), 0, image.rgba.data(), 0, nullptr) == 0) {
        const std::string why = png.message;
        png_image_free(&png);
        return makeError(Errc::io, file.string() + ": cannot write the PNG (" + why + ")");
    }
    return {};
}

Result<Image> readPng(const std::filesystem::path& file) {
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    if (png_image_begin_read_from_file(&png, file.c_str()) == 0) {
        const std::string why = png.message;
        png_image_free(&png);
        std::FILE* f = std::fopen(file.c_str(), "rb");
        if (f == nullptr) return makeError(Errc::io, file.string() + ": cannot open for reading");
        std::fclose(f);
        return makeError(Errc::parse, file.string() + ": not a valid PNG (" + why + ")");
    }
    png.format = PNG_FORMAT_RGBA;
    Image image;
    image.width = png.width;
    image.height = png.height;
    image.rgba.resize(PNG_IMAGE_SIZE(png));
    if (png_image_finish_read(&png, nullptr, image.rgba.data(), 0, nullptr) == 0) {
        const std::string why = png.message;
        png_image_free(&png);
        return makeError(Errc::parse, file.string() + ": bad PNG data (" + why + ")");
    }
    return image;
}

}  // namespace vqm::render
