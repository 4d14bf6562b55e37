// OSMesa context + mjrContext; frames read back and flipped to top-down rows.
#include "src/sim/camera.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <cstring>

#include "src/core/error.h"
#include "src/core/provenance.h"

namespace interp::sim {

struct Camera::Gl {
    OSMesaContext context = nullptr;
    std::vector<uint8_t> buffer;  // OSMesa's RGBA colour buffer
    mjvScene scene;
    mjrContext render;
    mjvOption option;
};

Camera::Camera(const Scene& scene, int width, int height) : gl_(new Gl), scene_(scene), width_(width), height_(height) {
    const mjModel* m = scene.model();
    if (width <= 0 || height <= 0 || width > m->vis.global.offwidth || height > m->vis.global.offheight) {
        delete gl_;
        fail(scene.path(), ": a ", width, "x", height, " frame does not fit the offscreen buffer (",
             m->vis.global.offwidth, "x", m->vis.global.offheight, ", <visual><global offwidth offheight>)");
    }
    gl_->context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!gl_->context) {
        delete gl_;
        fail("cannot create an OSMesa context (is libosmesa6 installed?)");
    }
    gl_->buffer.resize(static_cast<size_t>(width) * height * 4);
    if (!OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, width, height)) {
        OSMesaDestroyContext(gl_->context);
        delete gl_;
        fail("cannot make the OSMesa context current");
    }
    // Frames are the pixels this renderer drew: another Mesa or driver can change an image policy's
    // actions, so the files record it.
    provenance_note_renderer(cat("OSMesa: ", reinterpret_cast<const char*>(glGetString(GL_RENDERER)), ", OpenGL ",
                                 reinterpret_cast<const char*>(glGetString(GL_VERSION))));
    mjv_defaultScene(&gl_->scene);
    mjv_defaultOption(&gl_->option);
    mjr_defaultContext(&gl_->render);
    mjv_makeScene(m, &gl_->scene, 2000);
    mjr_makeContext(m, &gl_->render, mjFONTSCALE_100);
    mjr_setBuffer(mjFB_OFFSCREEN, &gl_->render);
}

Camera::~Camera() {
    // mjr_freeContext deletes GL objects by name in whichever context is current: make it this
    // camera's, or another context's textures (the workbench's) would go in its place.
    OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, width_, height_);
    mjr_freeContext(&gl_->render);
    mjv_freeScene(&gl_->scene);
    OSMesaDestroyContext(gl_->context);
    delete gl_;
}

Image Camera::render(Env& env, const std::string& view) {
    const mjModel* m = scene_.model();
    mjvCamera camera;
    mjv_defaultCamera(&camera);
    camera.type = mjCAMERA_FIXED;
    camera.fixedcamid = mj_name2id(m, mjOBJ_CAMERA, view.c_str());
    if (camera.fixedcamid < 0) fail(scene_.path(), ": no camera '", view, "' (front, side, top)");
    OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, width_, height_);
    mjv_updateScene(m, env.data(), &gl_->option, nullptr, &camera, mjCAT_ALL, &gl_->scene);
    mjrRect viewport{0, 0, width_, height_};
    mjr_render(viewport, &gl_->scene, &gl_->render);
    Image image;
    image.width = width_, image.height = height_;
    std::vector<uint8_t> bottom_up(static_cast<size_t>(width_) * height_ * 3);
    mjr_readPixels(bottom_up.data(), nullptr, viewport, &gl_->render);
    image.rgb.resize(bottom_up.size());
    size_t row = static_cast<size_t>(width_) * 3;
    for (int y = 0; y < height_; ++y) std::memcpy(&image.rgb[y * row], &bottom_up[(height_ - 1 - y) * row], row);
    return image;
}

}  // namespace interp::sim
