# interp_sim: MuJoCo scenes, task suites, success predicates, rollouts, scripted expert, offscreen
# camera (core).
add_library(interp_sim STATIC
  mujoco-messages.cpp
  scene.cpp
  env.cpp
  suite.cpp
  rollout.cpp
  expert.cpp
  camera.cpp
  frames.cpp)
target_link_libraries(interp_sim PUBLIC interp_core mujoco::mujoco PRIVATE Eigen3::Eigen PkgConfig::OSMESA)
target_compile_definitions(interp_sim PRIVATE INTERP_SIM_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
