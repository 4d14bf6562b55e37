# interp_cli: the interp executable, one thin file per subcommand (every library). The target is
# interp_cli because the library of the interp/ folder is `interp`; the binary is build/interp.
add_executable(interp_cli
  main.cpp
  args.cpp
  openvla-options.cpp
  run-record.cpp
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
  ui.cpp
  reproduce.cpp
  attribute.cpp
  evidence.cpp
  convert.cpp)
target_link_libraries(interp_cli PRIVATE interp_core interp_dist interp_embeddings interp interp_model interp_reports interp_sim
  interp_steer interp_ui interp_vision interp_vla CLI11::CLI11 Eigen3::Eigen mujoco::mujoco ${BLAS_LIBRARIES})
set_target_properties(interp_cli PROPERTIES OUTPUT_NAME interp RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# The versions of the Debian packages built against, for the provenance record (run-record.cpp).
foreach(package IN ITEMS libsentencepiece-dev libhnswlib-dev)
  execute_process(COMMAND dpkg-query -W -f=\${Version} ${package} OUTPUT_VARIABLE version RESULT_VARIABLE rc ERROR_QUIET)
  if(NOT rc EQUAL 0 OR version STREQUAL "")
    set(version "unknown")
  endif()
  string(REGEX REPLACE "^lib([a-z]+)-dev$" "\\1" name ${package})
  string(TOUPPER ${name} name)
  set_property(SOURCE run-record.cpp APPEND PROPERTY COMPILE_DEFINITIONS "INTERP_${name}_VERSION=\"${version}\"")
endforeach()
