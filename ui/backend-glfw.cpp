// Window backend: GLFW with ImGui's OpenGL3 renderer (GLSL 130). Needs a display (X11); on a
// machine without one, `interp ui --headless` renders the same panels through OSMesa.
//
// Input goes through the InputQueue, not through ImGui_ImplGlfw's callbacks: those write
// io.KeysDown and io.MouseDown as events arrive, and ImGui 1.86 reads that state once a frame, so a
// key pressed and released between two frames (xdotool, a quick tap while a frame renders) was
// lost. ImGui_ImplGlfw still does the rest (display size, time, clipboard, cursor shapes).
#include <GLFW/glfw3.h>

#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include "src/core/error.h"
#include "ui/backend.h"

namespace interp::ui {

namespace {

std::string glfw_error;

class GlfwBackend : public Backend {
public:
    GlfwBackend(int width, int height, const std::string& title) {
        glfwSetErrorCallback([](int, const char* message) { glfw_error = message; });
        if (!glfwInit()) fail("ui: cannot open a window (", glfw_error, "); without a display use --headless");
        glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
        glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 0);
        window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
        if (!window_) {
            glfwTerminate();
            fail("ui: cannot create a ", width, "x", height, " OpenGL 3 window (", glfw_error, "); without a display use --headless");
        }
        glfwMakeContextCurrent(window_);
        glfwSwapInterval(1);
        ImGui_ImplGlfw_InitForOpenGL(window_, false);  // our callbacks below, not its own
        install_callbacks();
        ImGui_ImplOpenGL3_Init("#version 130");
    }
    ~GlfwBackend() override {
        ImGui_ImplOpenGL3_Shutdown();
        ImGui_ImplGlfw_Shutdown();
        glfwDestroyWindow(window_);
        glfwTerminate();
    }

    bool begin_frame() override {
        // Sleep until input arrives, or 50 ms (ImGui's own timers: key repeat, cursor blink): an
        // idle window costs next to nothing. Input still queued (a release held back a frame) must
        // not wait for the next event: poll instead.
        if (input_.empty()) glfwWaitEventsTimeout(0.05);
        else glfwPollEvents();
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        input_apply(input_.next_frame(), ImGui::GetIO());  // after ImGui_ImplGlfw_NewFrame, which sets the mouse its own way
        return !glfwWindowShouldClose(window_);
    }
    void render() override {
        make_current();
        int w = 0, h = 0;
        glfwGetFramebufferSize(window_, &w, &h);
        glViewport(0, 0, w, h);
        glClearColor(0.09f, 0.10f, 0.12f, 1);
        glClear(GL_COLOR_BUFFER_BIT);
        ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    }
    void present() override { glfwSwapBuffers(window_); }
    std::vector<uint8_t> read_rgb(int& width, int& height) override {
        glfwGetFramebufferSize(window_, &width, &height);
        glReadBuffer(GL_BACK);
        return gl_read_rgb(width, height);
    }
    uintptr_t texture_rgb(const RgbImage& image, uintptr_t texture) override {
        make_current();
        return gl_texture_rgb(image, texture);
    }
    void cancel_close() override { glfwSetWindowShouldClose(window_, GLFW_FALSE); }

private:
    void make_current() {
        // Mesa's GLX skips a make-current of the context it holds current, unaware that OSMesa's
        // was made current since: release it first.
        glfwMakeContextCurrent(nullptr);
        glfwMakeContextCurrent(window_);
    }

    static InputQueue& queue_of(GLFWwindow* w) { return static_cast<GlfwBackend*>(glfwGetWindowUserPointer(w))->input_; }

    // Key, character, mouse button, scroll and cursor callbacks record into the queue. The window
    // focus callback is left out on purpose: GLFW itself sends a release for every key and button
    // held when the window loses focus, and ImGui's AddFocusEvent would clear io.KeysDown in
    // NewFrame, after the queue applied this frame's presses.
    void install_callbacks() {
        glfwSetWindowUserPointer(window_, this);
        glfwSetKeyCallback(window_, [](GLFWwindow* w, int key, int, int action, int mods) {
            if (action == GLFW_REPEAT) return;  // ImGui repeats held keys itself
            InputQueue& q = queue_of(w);
            // mods name the modifiers held at a key event; one pressed while another window had
            // the keyboard never sent its own press (on X11, a modifier's own event reports the
            // state before it, so only other keys are trusted).
            if (key < GLFW_KEY_LEFT_SHIFT || key > GLFW_KEY_RIGHT_SUPER)
                q.modifiers(mods & GLFW_MOD_CONTROL, mods & GLFW_MOD_SHIFT, mods & GLFW_MOD_ALT, mods & GLFW_MOD_SUPER);
            q.key(key, action == GLFW_PRESS);
        });
        glfwSetCharCallback(window_, [](GLFWwindow* w, unsigned int c) { queue_of(w).character(c); });
        glfwSetMouseButtonCallback(window_, [](GLFWwindow* w, int button, int action, int) {
            queue_of(w).mouse_button(button, action == GLFW_PRESS);
        });
        glfwSetScrollCallback(window_, [](GLFWwindow* w, double dx, double dy) {
            queue_of(w).scroll(static_cast<float>(dx), static_cast<float>(dy));
        });
        glfwSetCursorPosCallback(window_, [](GLFWwindow* w, double x, double y) {
            queue_of(w).mouse_pos(static_cast<float>(x), static_cast<float>(y));
        });
        glfwSetCursorEnterCallback(window_, [](GLFWwindow* w, int entered) {
            ImGui_ImplGlfw_CursorEnterCallback(w, entered);
            // Leaving with a button held is a drag: X11 keeps sending positions, so keep them.
            InputQueue& q = queue_of(w);
            bool held = false;
            for (int b = 0; b < InputQueue::kButtons; ++b) held = held || q.button_queued_down(b);
            if (!entered && !held) q.mouse_gone();
        });
    }

    GLFWwindow* window_ = nullptr;
};

}  // namespace

std::unique_ptr<Backend> backend_glfw(int width, int height, const std::string& title) {
    return std::make_unique<GlfwBackend>(width, height, title);
}

}  // namespace interp::ui
