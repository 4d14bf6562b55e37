# interp_cli: the interp executable, one thin file per subcommand (every library). The target is
# interp_cli because the library of the interp/ folder is `interp`; the binary is build/interp.
add_executable(interp_cli
  main.cpp
  args.cpp
  inspect.cpp
  synth.cpp
  project.cpp
  match.cpp
  filter.cpp
  index.cpp
  forward.cpp
  report.cpp
  sim.cpp
  train-policy.cpp
  eval.cpp
  train-rl.cpp
  tune-pid.cpp
  ui.cpp)
target_link_libraries(interp_cli PRIVATE interp_core interp_dist interp_embeddings interp interp_model interp_reports interp_sim
  interp_steer interp_ui interp_vision interp_vla CLI11::CLI11)
set_target_properties(interp_cli PROPERTIES OUTPUT_NAME interp RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
