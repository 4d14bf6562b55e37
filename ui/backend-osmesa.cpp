// Offscreen backend: an OSMesa RGBA buffer with ImGui's OpenGL2 renderer (legacy GL works on
// OSMesa without a window system), for headless runs and tests.
#include <GL/osmesa.h>

#include <backends/imgui_impl_opengl2.h>
#include <imgui.h>

#include "src/core/error.h"
#include "ui/backend.h"

namespace interp::ui {

namespace {

class OsmesaBackend : public Backend {
public:
    OsmesaBackend(int width, int height) : width_(width), height_(height), pixels_(static_cast<size_t>(width) * height * 4) {
        ctx_ = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
        if (!ctx_) fail("headless: cannot create an OSMesa context");
        if (!OSMesaMakeCurrent(ctx_, pixels_.data(), GL_UNSIGNED_BYTE, width, height)) {
            OSMesaDestroyContext(ctx_);
            fail("headless: cannot bind the OSMesa buffer (", width, "x", height, ")");
        }
        ImGuiIO& io = ImGui::GetIO();
        io.BackendPlatformName = "interp_headless";
        // The window backend's key layout (GLFW codes), so scripts and panels see the same keys.
        const std::pair<int, int> map[] = {
            {ImGuiKey_Tab, key::tab},         {ImGuiKey_LeftArrow, key::left},   {ImGuiKey_RightArrow, key::right},
            {ImGuiKey_UpArrow, key::up},      {ImGuiKey_DownArrow, key::down},   {ImGuiKey_PageUp, key::page_up},
            {ImGuiKey_PageDown, key::page_down}, {ImGuiKey_Home, key::home},     {ImGuiKey_End, key::end},
            {ImGuiKey_Insert, key::insert},   {ImGuiKey_Delete, key::del},       {ImGuiKey_Backspace, key::backspace},
            {ImGuiKey_Space, key::space},     {ImGuiKey_Enter, key::enter},      {ImGuiKey_Escape, key::escape},
            {ImGuiKey_KeyPadEnter, key::keypad_enter}, {ImGuiKey_A, 'A'}, {ImGuiKey_C, 'C'}, {ImGuiKey_V, 'V'},
            {ImGuiKey_X, 'X'}, {ImGuiKey_Y, 'Y'}, {ImGuiKey_Z, 'Z'}};
        for (const auto& [imgui_key, code] : map) io.KeyMap[imgui_key] = code;
        ImGui_ImplOpenGL2_Init();
    }
    ~OsmesaBackend() override {
        ImGui_ImplOpenGL2_Shutdown();
        OSMesaDestroyContext(ctx_);
    }

    bool begin_frame() override {
        ImGuiIO& io = ImGui::GetIO();
        io.DisplaySize = ImVec2(static_cast<float>(width_), static_cast<float>(height_));
        io.DisplayFramebufferScale = ImVec2(1, 1);
        io.DeltaTime = 1.0f / 60;  // frames are events, not wall time: runs are reproducible
        input_apply(input_.next_frame(), io);  // what the script player or a test queued, as in the window
        ImGui_ImplOpenGL2_NewFrame();
        return true;
    }

    void render() override {
        make_current();
        glViewport(0, 0, width_, height_);
        glClearColor(0.09f, 0.10f, 0.12f, 1);
        glClear(GL_COLOR_BUFFER_BIT);
        ImGui_ImplOpenGL2_RenderDrawData(ImGui::GetDrawData());
    }
    void present() override { glFinish(); }

    uintptr_t texture_rgb(const RgbImage& image, uintptr_t texture) override {
        make_current();
        return gl_texture_rgb(image, texture);
    }

    std::vector<uint8_t> read_rgb(int& width, int& height) override {
        width = width_, height = height_;
        return gl_read_rgb(width_, height_);
    }

private:
    void make_current() { OSMesaMakeCurrent(ctx_, pixels_.data(), GL_UNSIGNED_BYTE, width_, height_); }

    int width_, height_;
    std::vector<uint8_t> pixels_;
    OSMesaContext ctx_ = nullptr;
};

}  // namespace

std::unique_ptr<Backend> backend_osmesa(int width, int height) { return std::make_unique<OsmesaBackend>(width, height); }

}  // namespace interp::ui
