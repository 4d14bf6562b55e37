// What both backends share: reading the rendered frame back and writing it as a PNG (RGB: the
// OpenGL2 renderer's blending alters destination alpha, so alpha is left out).
#include "ui/backend.h"

#include <GL/gl.h>
#include <stb_image_write.h>

#include "core/atomic-file.h"
#include "core/error.h"

namespace interp::ui {

std::vector<uint8_t> gl_read_rgb(int width, int height) {
    glFinish();
    std::vector<uint8_t> rgb(static_cast<size_t>(width) * height * 3);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    for (int y = 0; y < height; ++y)
        glReadPixels(0, height - 1 - y, width, 1, GL_RGB, GL_UNSIGNED_BYTE, rgb.data() + static_cast<size_t>(y) * width * 3);
    return rgb;
}

void png_write_rgb(const std::string& path, const std::vector<uint8_t>& rgb, int width, int height) {
    std::string png;
    auto append = [](void* context, void* data, int size) {
        static_cast<std::string*>(context)->append(static_cast<const char*>(data), static_cast<size_t>(size));
    };
    if (!stbi_write_png_to_func(append, &png, width, height, 3, rgb.data(), width * 3))
        fail(path, ": cannot encode the screenshot as PNG");
    write_file_atomic(path, png);
}

}  // namespace interp::ui
