# interp_ui: the Dear ImGui workbench (core, interp, model; vla, sim and steer for the evidence and the step view). Dear ImGui 1.86 from libimgui-dev,
# whose static library carries the GLFW, OpenGL2 and OpenGL3 backends; OSMesa before GL on the
# link line so that the headless renderer's GL calls reach OSMesa.
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(GLFW REQUIRED IMPORTED_TARGET glfw3)
pkg_check_modules(GL REQUIRED IMPORTED_TARGET gl)
add_library(interp_ui STATIC
  state.cpp
  workspace.cpp
  script.cpp
  input-queue.cpp
  panels.cpp
  evidence-panel.cpp
  step-probe.cpp
  step-view.cpp
  workbench.cpp
  backend.cpp
  backend-osmesa.cpp
  backend-glfw.cpp)
target_link_libraries(interp_ui PUBLIC interp_core interp interp_model interp_steer interp_vla interp_sim PkgConfig::IMGUI PRIVATE PkgConfig::OSMESA PkgConfig::GLFW PkgConfig::GL)
