// What both backends share: textures from RGB images, reading the rendered frame back as RGB (the OpenGL2 renderer's
// blending alters destination alpha, so alpha is left out; core/png writes it), and handing a
// frame's queued input to ImGui.
#include "ui/backend.h"

#include <GL/gl.h>
#include <imgui.h>

namespace interp::ui {

std::vector<uint8_t> gl_read_rgb(int width, int height) {
    glFinish();
    std::vector<uint8_t> rgb(static_cast<size_t>(width) * height * 3);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    for (int y = 0; y < height; ++y)
        glReadPixels(0, height - 1 - y, width, 1, GL_RGB, GL_UNSIGNED_BYTE, rgb.data() + static_cast<size_t>(y) * width * 3);
    return rgb;
}

uintptr_t gl_texture_rgb(const RgbImage& image, uintptr_t texture) {
    GLuint name = static_cast<GLuint>(texture);
    if (!name) glGenTextures(1, &name);
    glBindTexture(GL_TEXTURE_2D, name);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB, image.width, image.height, 0, GL_RGB, GL_UNSIGNED_BYTE, image.rgb.data());
    return name;
}

void input_apply(const InputState& s, ImGuiIO& io) {
    static_assert(kInputKeys == IM_ARRAYSIZE(ImGuiIO::KeysDown) && kInputButtons == IM_ARRAYSIZE(ImGuiIO::MouseDown));
    for (int k = 0; k < kInputKeys; ++k) io.KeysDown[k] = s.keys[k];
    io.KeyCtrl = s.ctrl, io.KeyShift = s.shift, io.KeyAlt = s.alt, io.KeySuper = s.super;
    for (int b = 0; b < kInputButtons; ++b) io.MouseDown[b] = s.buttons[b];
    io.MousePos = ImVec2(s.mouse_x, s.mouse_y);
    io.MouseWheelH += s.wheel_x;
    io.MouseWheel += s.wheel_y;
    for (const unsigned int c : s.characters) io.AddInputCharacter(c);
}

}  // namespace interp::ui
