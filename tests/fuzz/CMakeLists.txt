# libFuzzer targets for every loader a user's file reaches, built apart from the main build (g++)
# with clang, AddressSanitizer and UBSan: the library sources they need are compiled once into
# interp_fuzz_libs, and each <name>_fuzz.cpp links it. Configured, built and run by run.sh.
cmake_minimum_required(VERSION 3.25)
project(interp_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(PkgConfig REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(SENTENCEPIECE REQUIRED IMPORTED_TARGET sentencepiece)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
set(BLA_VENDOR OpenBLAS)
find_package(BLAS REQUIRED)
find_package(mujoco CONFIG REQUIRED)
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES /usr/include)  # as the main build
find_package(Eigen3 REQUIRED NO_MODULE)

set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
find_path(MUSTACHE_INCLUDE_DIR kainjow/mustache.hpp REQUIRED)
# The report's templates, built into the code as in the main build.
include(${root}/reports/templates.cmake)
interp_report_templates(${CMAKE_CURRENT_BINARY_DIR})
# The build's commit, as in the main build (src/core/CMakeLists.txt).
add_custom_target(interp_fuzz_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${root} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/build-info.cpp -DVERSION=fuzz
          -P ${root}/cmake/build-info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/build-info.cpp)
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all)
add_library(interp_fuzz_libs STATIC
  ${root}/src/core/error.cpp
  ${root}/src/core/mapped-file.cpp
  ${root}/src/core/dtype.cpp
  ${root}/src/core/safetensors.cpp
  ${root}/src/core/gguf.cpp
  ${root}/src/core/atomic-file.cpp
  ${root}/src/core/json-file.cpp
  ${root}/src/core/json-fields.cpp
  ${root}/src/core/progress.cpp
  ${root}/src/core/hash.cpp
  ${root}/src/core/gemm-bf16.cpp
  ${root}/src/core/threads.cpp
  ${root}/src/core/vec-math.cpp
  ${root}/src/core/stats.cpp
  ${root}/src/core/provenance.cpp
  ${root}/src/core/png.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/build-info.cpp
  ${root}/src/dist/cluster.cpp
  ${root}/src/model/config.cpp
  ${root}/src/model/checkpoint.cpp
  ${root}/src/model/gguf-model.cpp
  ${root}/src/model/tokenizer.cpp
  ${root}/src/model/norm.cpp
  ${root}/src/model/neuron-id.cpp
  ${root}/embeddings/mixture-search.cpp
  ${root}/embeddings/neuron-index.cpp
  ${root}/interp/concepts.cpp
  ${root}/interp/projection.cpp
  ${root}/interp/projection-cache.cpp
  ${root}/interp/neuron-set.cpp
  ${root}/interp/filter.cpp
  ${root}/ui/state.cpp
  ${root}/ui/script.cpp
  ${root}/ui/input-queue.cpp
  ${root}/reports/figures.cpp
  ${root}/reports/steering.cpp
  ${root}/reports/report.cpp
  ${REPORT_TEMPLATE_SOURCES}
  ${root}/src/steer/metrics.cpp
  ${root}/src/steer/eval-read.cpp
  ${root}/src/steer/eval-summary.cpp
  ${root}/src/steer/controller-spec.cpp
  ${root}/src/steer/evidence-read.cpp
  ${root}/src/policy/ops.cpp
  ${root}/src/policy/network.cpp
  ${root}/src/policy/network-file.cpp
  ${root}/src/sim/scene.cpp
  ${root}/src/sim/mujoco-messages.cpp
  ${root}/src/sim/env.cpp
  ${root}/src/sim/suite.cpp
  # RL controller files (steer/rl.h) and what their reader's library reaches: the runner, the
  # embedded policy, the engine and the rollout.
  ${root}/src/steer/ppo.cpp
  ${root}/src/steer/rl.cpp
  ${root}/src/steer/controller.cpp
  ${root}/src/steer/runner.cpp
  ${root}/src/sim/rollout.cpp
  ${root}/src/sim/expert.cpp
  ${root}/src/model/engine.cpp
  ${root}/src/model/ffn-hook.cpp
  ${root}/src/model/actions.cpp
  ${root}/src/vla/policy.cpp
  ${root}/src/vla/observation.cpp
  ${root}/src/vla/grammar.cpp
  ${root}/src/vla/prompt.cpp)
# hnswlib's SSE search prefetches the element named by the slot after a node's last link, which
# may hold any value (a full list's next int is the first float of the node's vector): pointer
# arithmetic on it is undefined behaviour, though a prefetch never reads or faults. Without
# manual vectorization hnswlib has no prefetches, so UBSan and ASan judge the reads that are real.
set_source_files_properties(${root}/embeddings/neuron-index.cpp PROPERTIES COMPILE_DEFINITIONS NO_MANUAL_VECTORIZATION)
add_dependencies(interp_fuzz_libs interp_fuzz_build_info)
target_include_directories(interp_fuzz_libs PUBLIC ${root} PRIVATE ${MUSTACHE_INCLUDE_DIR})
target_compile_definitions(interp_fuzz_libs PRIVATE INTERP_SIM_DIR="${root}/src/sim" INTERP_CONCEPTS_DIR="${root}/concepts")
target_compile_options(interp_fuzz_libs PUBLIC -g -O1 -march=native ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(interp_fuzz_libs PUBLIC nlohmann_json::nlohmann_json PkgConfig::SENTENCEPIECE PkgConfig::XXHASH
  ${BLAS_LIBRARIES} Threads::Threads mujoco::mujoco Eigen3::Eigen PRIVATE PkgConfig::PLPLOT PkgConfig::STB)

# add_fuzz_target(NAME): NAME_fuzz from NAME_fuzz.cpp; run.sh runs it on seeds/NAME/ (and NAME.dict).
function(add_fuzz_target name)
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE interp_fuzz_libs)
  target_compile_definitions(${name}_fuzz PRIVATE INTERP_FUZZ_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
  target_compile_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer ${sanitizers})
endfunction()

add_fuzz_target(safetensors)
add_fuzz_target(config)
add_fuzz_target(shard-index)
add_fuzz_target(projection-cache)
add_fuzz_target(ui-session)
add_fuzz_target(neuron-files)
add_fuzz_target(suite)
add_fuzz_target(concept)
add_fuzz_target(eval)
add_fuzz_target(report)
add_fuzz_target(rl)
add_fuzz_target(ui-script)
add_fuzz_target(neuron-index)
add_fuzz_target(policy-config)
add_fuzz_target(decisions)
add_fuzz_target(evidence)
add_fuzz_target(gguf)
