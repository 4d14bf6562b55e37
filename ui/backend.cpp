// What both backends share: reading the rendered frame back as RGB (the OpenGL2 renderer's
// blending alters destination alpha, so alpha is left out; core/png writes it).
#include "ui/backend.h"

#include <GL/gl.h>

namespace interp::ui {

std::vector<uint8_t> gl_read_rgb(int width, int height) {
    glFinish();
    std::vector<uint8_t> rgb(static_cast<size_t>(width) * height * 3);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    for (int y = 0; y < height; ++y)
        glReadPixels(0, height - 1 - y, width, 1, GL_RGB, GL_UNSIGNED_BYTE, rgb.data() + static_cast<size_t>(y) * width * 3);
    return rgb;
}

}  // namespace interp::ui
