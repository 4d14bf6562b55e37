// The two ways the workbench reaches a screen, behind one small interface: a GLFW window with the
// OpenGL3 renderer (backend-glfw.cpp), and an OSMesa offscreen buffer with the OpenGL2 renderer
// (backend-osmesa.cpp) for machines without a display and for tests. Everything else — panels,
// scripted input, state — is shared. Both backends use GLFW's key codes as ImGui's native key
// indices (io.KeysDown), so the panels and the script player name keys the same way in both, and
// both take their input from one InputQueue (ui/input-queue.h), which the window's callbacks,
// the script player and tests fill alike.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "src/core/png.h"
#include "ui/input-queue.h"

struct ImGuiIO;

namespace interp::ui {

// GLFW key codes (GLFW/glfw3.h): letters and digits are their upper-case ASCII codes.
namespace key {
constexpr int space = 32, escape = 256, enter = 257, tab = 258, backspace = 259, insert = 260, del = 261,
              right = 262, left = 263, down = 264, up = 265, page_up = 266, page_down = 267, home = 268, end = 269,
              keypad_enter = 335, left_shift = 340, left_control = 341, left_alt = 342, left_super = 343,
              right_shift = 344, right_control = 345, right_alt = 346, right_super = 347;
}  // namespace key

class Backend {
public:
    virtual ~Backend() = default;
    // Polls input into input(), applies what of it this frame takes to ImGuiIO, and starts an ImGui
    // frame on the backend's side (call before ImGui::NewFrame). Returns false when the window was
    // asked to close (the title bar's close button).
    virtual bool begin_frame() = 0;
    // Renders ImGui's draw data; `present` swaps it to the screen (no-op offscreen). Makes the
    // backend's own GL context current first, as texture_rgb does.
    virtual void render() = 0;
    virtual void present() = 0;
    // After render(): the frame as RGB rows, top row first.
    virtual std::vector<uint8_t> read_rgb(int& width, int& height) = 0;
    // Uploads `image` as a texture ImGui::Image can draw (its GL name), into `texture` when that is
    // not 0. Makes the backend's own GL context current first: a scene camera's OSMesa context
    // (the step view's frames, the frames an OpenVLA policy sees) is made current while it renders.
    virtual uintptr_t texture_rgb(const RgbImage& image, uintptr_t texture) = 0;
    // Tells the window not to close after all (the person cancelled the quit).
    virtual void cancel_close() {}
    // Where input is recorded before begin_frame applies it: events queued between two frames act
    // in the order they happened, each press exactly once (ui/input-queue.h).
    InputQueue& input() { return input_; }

protected:
    InputQueue input_;
};

// Both create the ImGui context's renderer and platform state; the ImGui context itself must exist.
// Throw Error when they cannot (no display: "use --headless").
std::unique_ptr<Backend> backend_osmesa(int width, int height);
std::unique_ptr<Backend> backend_glfw(int width, int height, const std::string& title);

// The current GL framebuffer's pixels as RGB rows, top row first (GL's rows go bottom-up).
std::vector<uint8_t> gl_read_rgb(int width, int height);

// Uploads RGB rows into a GL texture (a new one when `texture` is 0) in the current context.
uintptr_t gl_texture_rgb(const RgbImage& image, uintptr_t texture);

// Writes a frame's input (InputQueue::next_frame) into ImGuiIO: the whole state of keys,
// modifiers, buttons and mouse position, over whatever else put any there (ImGui_ImplGlfw's
// NewFrame sets the mouse), and adds the frame's scrolling and characters.
void input_apply(const InputState& s, ImGuiIO& io);

}  // namespace interp::ui
