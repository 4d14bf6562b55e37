// RGB8 images (rows top-down) and PNG files: written atomically (stb_image_write via Debian's
// libstb) and read (stb_image, after our own check of the header).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace interp::inline core {

struct RgbImage {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;  // rows top-down, 3 bytes per pixel
};

// Throws Error "path: cannot write PNG" when encoding or writing fails.
void png_write(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb);

// Reads a PNG of 8-bit grey, grey + alpha, RGB or RGBA as RGB (grey replicated, alpha dropped,
// as Pillow's convert("RGB")). Throws Error "path: ..." for a file that cannot be read, is not
// a PNG, or is a 16-bit or palette image (convert it to 8-bit RGB first).
RgbImage png_read_rgb(const std::string& path);

}  // namespace interp::core
