# The test suite: one doctest executable whose test cases mirror the source folders, discovered
# into CTest one case at a time, plus short libFuzzer runs of the loaders (fuzz/).
#
# doctest 2.4.9 is the first whose doctest_discover_tests escapes commas in test names (before it,
# "a, b" became a filter that matched nothing). main.cpp guards the rule: a run in which no test
# case passed the filters fails, so no CTest entry can pass having run nothing (it also catches a
# ';' in a test name, which CMake reads as a list separator: name tests without one).
find_package(doctest 2.4.9 REQUIRED)
include(doctest)

add_executable(interp_tests
  main.cpp
  helpers.cpp
  core/dtype_test.cpp
  core/safetensors_test.cpp
  core/atomic-file_test.cpp
  core/progress_test.cpp
  core/threads_test.cpp
  core/gemm-bf16_test.cpp
  core/vec-math_test.cpp
  core/stats_test.cpp
  model/config_test.cpp
  model/tokenizer_test.cpp
  model/checkpoint_test.cpp
  model/synth_test.cpp
  model/engine_test.cpp
  model/neuron-id_test.cpp
  model/ffn-hook_test.cpp
  model/generate_test.cpp
  model/actions_test.cpp
  model/vocab-train_test.cpp
  interp/projection_test.cpp
  interp/projection-cache_test.cpp
  interp/match_test.cpp
  interp/neuron-set_test.cpp
  interp/neuron-hook_test.cpp
  embeddings/mixture-search_test.cpp
  embeddings/neuron-index_test.cpp
  embeddings/recall_test.cpp
  cli/index_test.cpp
  cli/forward_test.cpp
  cli/neuron-files_test.cpp
  reports/report_test.cpp
  cli/inspect_test.cpp
  cli/synth_test.cpp
  cli/sim_test.cpp
  cli/workers_test.cpp
  cli/sim-policy_test.cpp
  cli/args_test.cpp
  sim/suite_test.cpp
  sim/env_test.cpp
  sim/expert_test.cpp
  sim/camera_test.cpp
  sim/frames_test.cpp
  sim/rollout_test.cpp
  sim/mujoco-messages_test.cpp
  ui/state_test.cpp
  ui/script_test.cpp
  ui/input-queue_test.cpp
  ui/workbench_test.cpp
  ui/step-probe_test.cpp
  core/gguf_test.cpp
  model/gguf-model_test.cpp
  llamacpp/llamacpp.cpp
  vision/openvla-vision_test.cpp
  policy/gradcheck.cpp
  policy/ops_test.cpp
  policy/network_test.cpp
  policy/optimizer_test.cpp
  policy/network-file_test.cpp
  vla/grammar_test.cpp
  vla/train_test.cpp
  vla/policy-fixture.cpp
  vla/policy_test.cpp
  vla/minivla_test.cpp
  vla/openvla_test.cpp
  steer/controller_test.cpp
  steer/metrics_test.cpp
  steer/runner_test.cpp
  steer/ppo_test.cpp
  steer/rl_test.cpp
  cli/eval_test.cpp
  cli/reproduce_test.cpp
  interp/attribution_test.cpp
  cli/evidence_test.cpp
  dist/mpi_test.cpp
  dist/index-mpi_test.cpp)
target_link_libraries(interp_tests PRIVATE interp interp_reports interp_sim interp_ui interp_policy interp_vision interp_vla interp_steer PkgConfig::STB
  doctest::doctest)
target_include_directories(interp_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(interp_tests PRIVATE
  INTERP_BINARY="$<TARGET_FILE:interp_cli>"
  INTERP_LLAMACPP_LOGITS="$<TARGET_FILE:llamacpp_logits>"
  INTERP_TESTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  INTERP_PYTHON="/usr/bin/python3")
if(INTERP_MPI)
  target_compile_definitions(interp_tests PRIVATE INTERP_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
add_dependencies(interp_tests interp_cli)
# llama.cpp's logits for a GGUF, through its C API loaded at run time (llamacpp/logits.cpp): the
# reference the GGUF tests hold interp to. Needs no llama.cpp headers; the libraries come from npm.
add_executable(llamacpp_logits llamacpp/logits.cpp)
target_link_libraries(llamacpp_logits PRIVATE ${CMAKE_DL_LIBS})
add_dependencies(interp_tests llamacpp_logits)
# A case that calls test::skip (a missing tool or CPU feature) exits 77: CTest shows it as skipped.
doctest_discover_tests(interp_tests PROPERTIES SKIP_RETURN_CODE 77)
# Folders, libraries and includes agree (docs/DESIGN.md, "Layers"), and the check itself finds a
# planted fault.
add_test(NAME layers.includes-match-links COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check-layers.py ${PROJECT_SOURCE_DIR})
add_test(NAME layers.the-check-finds-planted-faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check-layers-test.sh)
# The guard guarded: a filter that matches no test case must fail with main.cpp's message.
add_test(NAME tests.a-filter-matching-nothing-fails COMMAND interp_tests --test-case=no-such-test-case)
set_tests_properties(tests.a-filter-matching-nothing-fails PROPERTIES
  PASS_REGULAR_EXPRESSION "no test case passed the filters")

# Fuzzing needs clang's libFuzzer: a separate build of the loaders (fuzz/CMakeLists.txt), made
# once by the fuzz.build entry, then a short run of each target from its seeds: 16 s for the
# safetensors parser, 8 s for GGUF, 6 s for each other loader (114 s in all). Without clang++ they
# show as skipped.
set(fuzz_build ${CMAKE_BINARY_DIR}/fuzz)
set(fuzz_run ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh)
add_test(NAME fuzz.build COMMAND ${fuzz_run} ${fuzz_build} 0)
set_tests_properties(fuzz.build PROPERTIES FIXTURES_SETUP fuzz_targets SKIP_RETURN_CODE 77 TIMEOUT 1800)
function(add_fuzz_run target seconds)
  add_test(NAME fuzz.${target} COMMAND ${fuzz_run} --no-build ${fuzz_build} ${seconds} ${target})
  set_tests_properties(fuzz.${target} PROPERTIES FIXTURES_REQUIRED fuzz_targets SKIP_RETURN_CODE 77 TIMEOUT 300)
endfunction()
add_fuzz_run(safetensors 16)
add_fuzz_run(config 6)
add_fuzz_run(shard-index 6)
add_fuzz_run(projection-cache 6)
add_fuzz_run(ui-session 6)
add_fuzz_run(neuron-files 6)
add_fuzz_run(suite 6)
add_fuzz_run(concept 6)
add_fuzz_run(eval 6)
add_fuzz_run(report 6)
add_fuzz_run(rl 6)
add_fuzz_run(ui-script 6)
add_fuzz_run(neuron-index 6)
add_fuzz_run(policy-config 6)
add_fuzz_run(decisions 6)
add_fuzz_run(evidence 6)
add_fuzz_run(gguf 8)
