# The test suite: one doctest executable whose test cases mirror the source folders, discovered
# into CTest one case at a time, plus a short libFuzzer run of the safetensors parser.
find_package(doctest REQUIRED)
include(doctest)

add_executable(interp_tests
  main.cpp
  helpers.cpp
  core/dtype_test.cpp
  core/safetensors_test.cpp
  core/atomic-file_test.cpp
  core/progress_test.cpp
  model/config_test.cpp
  model/tokenizer_test.cpp
  model/checkpoint_test.cpp
  model/synth_test.cpp
  model/engine_test.cpp
  model/actions_test.cpp
  model/vocab-train_test.cpp
  interp/projection_test.cpp
  interp/projection-cache_test.cpp
  interp/match_test.cpp
  embeddings/mixture-search_test.cpp
  embeddings/neuron-index_test.cpp
  cli/index_test.cpp
  cli/forward_test.cpp
  reports/report_test.cpp
  cli/inspect_test.cpp
  cli/synth_test.cpp
  cli/sim_test.cpp
  sim/suite_test.cpp
  sim/env_test.cpp
  sim/expert_test.cpp
  sim/camera_test.cpp
  ui/state_test.cpp
  ui/script_test.cpp
  ui/workbench_test.cpp)
target_link_libraries(interp_tests PRIVATE interp_neurons interp_reports interp_sim interp_ui PkgConfig::STB doctest::doctest)
target_include_directories(interp_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(interp_tests PRIVATE
  INTERP_BINARY="$<TARGET_FILE:interp>"
  INTERP_TESTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  INTERP_PYTHON="/usr/bin/python3")
add_dependencies(interp_tests interp)
doctest_discover_tests(interp_tests)

# Fuzzing needs clang's libFuzzer: a separate small build of the parser, run for a few seconds.
add_test(NAME fuzz.safetensors
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh ${CMAKE_BINARY_DIR}/fuzz 30)
set_tests_properties(fuzz.safetensors PROPERTIES TIMEOUT 600)
