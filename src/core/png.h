// PNG images out: RGB8 pixels, rows top-down, written atomically (stb_image_write via Debian's libstb).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace interp::inline core {

// Throws Error "path: cannot write PNG" when encoding or writing fails.
void png_write(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb);

}  // namespace interp::core
