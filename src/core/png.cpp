// PNG encoding into memory, then one atomic write.
#include "src/core/png.h"

#include <stb_image_write.h>

#include "src/core/atomic-file.h"
#include "src/core/error.h"

namespace interp::inline core {

void png_write(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb) {
    if (width <= 0 || height <= 0 || rgb.size() != static_cast<size_t>(width) * height * 3)
        fail(path, ": cannot write PNG: ", width, "x", height, " image with ", rgb.size(), " bytes of RGB");
    std::string png;
    auto append = [](void* context, void* data, int size) { static_cast<std::string*>(context)->append(static_cast<char*>(data), size); };
    if (!stbi_write_png_to_func(append, &png, width, height, 3, rgb.data(), width * 3)) fail(path, ": cannot write PNG: encoding failed");
    write_file_atomic(path, png);
}

}  // namespace interp::core
