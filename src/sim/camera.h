// An offscreen camera for a scene: MuJoCo's renderer on an OSMesa (software OpenGL) context, so
// frames come out on machines without a display or GPU. One Camera owns one GL context; make and
// use it on one thread. ~20 ms per 320×240 frame on this machine's CPU.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/core/png.h"
#include "src/sim/env.h"

namespace interp::sim {

using Image = RgbImage;  // core/png.h: RGB8, rows top-down

class Camera {
public:
    // Throws Error when the size exceeds the scene's offscreen buffer (<visual><global offwidth>)
    // or no OSMesa context can be made.
    Camera(const Scene& scene, int width, int height);
    ~Camera();
    Camera(const Camera&) = delete;
    Camera& operator=(const Camera&) = delete;

    // Renders the env's current state from the scene camera called `view` ("front", "side", "top").
    Image render(Env& env, const std::string& view = "front");

private:
    struct Gl;
    Gl* gl_;
    const Scene& scene_;
    int width_, height_;
};

}  // namespace interp::sim
