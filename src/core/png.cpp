// PNG encoding into memory, then one atomic write.
#include "src/core/png.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <memory>

#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/mapped-file.h"

namespace interp::inline core {

void png_write(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb) {
    if (width <= 0 || height <= 0 || rgb.size() != static_cast<size_t>(width) * height * 3)
        fail(path, ": cannot write PNG: ", width, "x", height, " image with ", rgb.size(), " bytes of RGB");
    std::string png;
    auto append = [](void* context, void* data, int size) { static_cast<std::string*>(context)->append(static_cast<char*>(data), size); };
    if (!stbi_write_png_to_func(append, &png, width, height, 3, rgb.data(), width * 3)) fail(path, ": cannot write PNG: encoding failed");
    write_file_atomic(path, png);
}


RgbImage png_read_rgb(const std::string& path) {
    const MappedFile file(path);
    const auto* bytes = static_cast<const uint8_t*>(file.data());
    const int64_t size = static_cast<int64_t>(file.size());
    static const uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (size < 33 || !std::equal(signature, signature + 8, bytes) || std::string(bytes + 12, bytes + 16) != "IHDR")
        fail(path, ": not a PNG file");
    const int depth = bytes[24], colour = bytes[25];
    if (colour == 3) fail(path, ": a palette PNG; give 8-bit grey, RGB or RGBA (convert it first)");
    if (depth != 8) fail(path, ": a ", depth, "-bit PNG; give 8-bit grey, RGB or RGBA (convert it first)");
    if (colour != 0 && colour != 2 && colour != 4 && colour != 6) fail(path, ": PNG colour type ", colour, " is not grey, RGB or RGBA");
    int w = 0, h = 0, channels = 0;
    std::unique_ptr<uint8_t, void (*)(void*)> pixels(stbi_load_from_memory(bytes, static_cast<int>(size), &w, &h, &channels, 3),
                                                     stbi_image_free);
    if (!pixels) fail(path, ": cannot decode the PNG (", stbi_failure_reason(), ")");
    RgbImage image{w, h, {}};
    image.rgb.assign(pixels.get(), pixels.get() + static_cast<size_t>(w) * h * 3);
    return image;
}

}  // namespace interp::core
