// Window backend: GLFW with ImGui's OpenGL3 renderer (GLSL 130). Needs a display (X11); on a
// machine without one, `interp ui --headless` renders the same panels through OSMesa.
#include <GLFW/glfw3.h>

#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include "core/error.h"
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
        ImGui_ImplGlfw_InitForOpenGL(window_, true);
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
        // idle window costs next to nothing.
        glfwWaitEventsTimeout(0.05);
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        return !glfwWindowShouldClose(window_);
    }
    void render() override {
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
    void cancel_close() override { glfwSetWindowShouldClose(window_, GLFW_FALSE); }

private:
    GLFWwindow* window_ = nullptr;
};

}  // namespace

std::unique_ptr<Backend> backend_glfw(int width, int height, const std::string& title) {
    return std::make_unique<GlfwBackend>(width, height, title);
}

}  // namespace interp::ui
