# interp: find, curate and validate concept neurons in LLaMA-family models.
cmake_minimum_required(VERSION 3.25)
project(interp VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(INTERP_NATIVE "Tune for this CPU (-march=native: AVX-512 kernels, hnswlib distances)" ON)
option(INTERP_TESTS "Build the test suite" ON)
option(INTERP_MPI "Build with MPI, so that mpirun -n N interp ... splits project, index build, sim and eval over ranks" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(INTERP_NATIVE)
  add_compile_options(-march=native)
endif()

find_package(PkgConfig REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
pkg_check_modules(SENTENCEPIECE REQUIRED IMPORTED_TARGET sentencepiece)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
set(BLA_VENDOR OpenBLAS)
find_package(BLAS REQUIRED)

# src/core: errors, mapped files, safetensors, JSON, progress, atomic writes (system libraries only).
add_library(interp_core STATIC
  src/core/error.cpp
  src/core/mapped-file.cpp
  src/core/dtype.cpp
  src/core/safetensors.cpp
  src/core/atomic-file.cpp
  src/core/json-file.cpp
  src/core/json-fields.cpp
  src/core/progress.cpp
  src/core/hash.cpp
  src/core/gemm-bf16.cpp
  src/core/png.cpp
  src/core/stats.cpp)
target_include_directories(interp_core PUBLIC src)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
target_link_libraries(interp_core PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::XXHASH PkgConfig::STB)

# src/dist: ranks under MPI (mpirun, srun) or one process: shares of work, results gathered on
# rank 0, errors agreed (core; Open MPI's C library from libopenmpi-dev when INTERP_MPI is on).
add_library(interp_dist STATIC src/dist/cluster.cpp)
target_link_libraries(interp_dist PUBLIC interp_core PRIVATE CLI11::CLI11 Threads::Threads)
if(INTERP_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
  target_link_libraries(interp_dist PRIVATE MPI::MPI_C)
  target_compile_definitions(interp_dist PRIVATE INTERP_HAVE_MPI)
endif()

# src/model: LLaMA config, checkpoint views, tokenizer, synthetic checkpoints.
add_library(interp_model STATIC
  src/model/config.cpp
  src/model/checkpoint.cpp
  src/model/tokenizer.cpp
  src/model/synth.cpp
  src/model/synth-corpus.cpp
  src/model/engine.cpp
  src/model/norm.cpp
  src/model/neuron-id.cpp
  src/model/ffn-hook.cpp
  src/model/generate.cpp
  src/model/actions.cpp
  src/model/vocab-train.cpp)
target_link_libraries(interp_model PUBLIC interp_core PRIVATE PkgConfig::SENTENCEPIECE ${BLAS_LIBRARIES} Threads::Threads Eigen3::Eigen)

# embeddings/: neuron-embedding search, exact and approximate (core only).
# hnswlib is header-only and defines non-inline functions: only neuron-index.cpp includes it.
find_path(HNSWLIB_INCLUDE_DIR hnswlib/hnswlib.h REQUIRED)
add_library(interp_embeddings STATIC
  embeddings/mixture-search.cpp
  embeddings/neuron-index.cpp
  embeddings/neuron-search.cpp
  embeddings/recall.cpp)
target_include_directories(interp_embeddings PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${HNSWLIB_INCLUDE_DIR})
target_link_libraries(interp_embeddings PUBLIC interp_core PRIVATE interp_dist ${BLAS_LIBRARIES} Threads::Threads)

# interp/: vocabulary projection, semantic embeddings, matching (core, model, embeddings).
add_library(interp_neurons STATIC
  interp/projection.cpp
  interp/projection-cache.cpp
  interp/concepts.cpp
  interp/match.cpp
  interp/neuron-set.cpp
  interp/neuron-hook.cpp
  interp/filter.cpp)
target_include_directories(interp_neurons PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(interp_neurons PUBLIC interp_model interp_embeddings PRIVATE interp_dist ${BLAS_LIBRARIES} Threads::Threads)
target_compile_definitions(interp_neurons PRIVATE INTERP_CONCEPTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/concepts")

# src/steer/metrics: CTRL-STEER's metrics, shared by the steering runner and the report (core).
add_library(interp_steer_metrics STATIC src/steer/metrics.cpp src/steer/eval-read.cpp)
target_link_libraries(interp_steer_metrics PUBLIC interp_core)

# reports/: HTML pages with PLplot figures (core; reads candidates and neuron sets as JSON).
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
find_path(MUSTACHE_INCLUDE_DIR kainjow/mustache.hpp REQUIRED)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report-template.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/reports/report.html.mustache
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/report-template.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/reports/embed-template.cmake
  DEPENDS reports/report.html.mustache reports/embed-template.cmake)
add_library(interp_reports STATIC
  reports/figures.cpp
  reports/steering.cpp
  reports/report.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/report-template.cpp)
target_include_directories(interp_reports PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${MUSTACHE_INCLUDE_DIR})
target_link_libraries(interp_reports PUBLIC interp_neurons interp_steer_metrics PRIVATE PkgConfig::PLPLOT)

# src/sim: MuJoCo scenes, task suites, success predicates, scripted expert, offscreen camera (core only).
find_package(mujoco CONFIG REQUIRED)
# Debian's mujoco config names /usr/include/libqhull_r, which only libqhull-dev provides; the
# headers we use live under /usr/include/mujoco.
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES /usr/include)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
add_library(interp_sim STATIC
  src/sim/mujoco-messages.cpp
  src/sim/scene.cpp
  src/sim/env.cpp
  src/sim/suite.cpp
  src/sim/rollout.cpp
  src/sim/expert.cpp
  src/sim/camera.cpp
  src/sim/frames.cpp)
target_link_libraries(interp_sim PUBLIC interp_core mujoco::mujoco PRIVATE Eigen3::Eigen PkgConfig::OSMESA)
target_compile_definitions(interp_sim PRIVATE INTERP_SIM_DIR="${CMAKE_CURRENT_SOURCE_DIR}/src/sim")

# src/policy: the embedded VLA's training core: operations with hand-written backward passes, the
# trainable LLaMA with its observation projector, AdamW, HF-layout checkpoints (core, model).
add_library(interp_policy STATIC
  src/policy/ops.cpp
  src/policy/network.cpp
  src/policy/optimizer.cpp
  src/policy/network-file.cpp)
target_link_libraries(interp_policy PUBLIC interp_core interp_model PRIVATE ${BLAS_LIBRARIES} Threads::Threads)

# src/steer's PPO core: actor-critic, normalisers, rollout buffer, clipped-objective update,
# behaviour cloning, the controller file (core, policy's operations; Eigen for the orthogonal init).
add_library(interp_ppo STATIC src/steer/ppo.cpp)
target_include_directories(interp_ppo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(interp_ppo PUBLIC interp_core interp_policy PRIVATE Eigen3::Eigen)

# src/vla: the embedded vision-free VLA on top of the policy network: the observation encoding,
# the action grammar, the prompt layout, demonstrations, training and the acting policy (policy,
# sim, neurons).
add_library(interp_vla STATIC
  src/vla/observation.cpp
  src/vla/grammar.cpp
  src/vla/prompt.cpp
  src/vla/policy.cpp
  src/vla/demos.cpp
  src/vla/train.cpp)
target_link_libraries(interp_vla PUBLIC interp_policy interp_sim interp_neurons PRIVATE Threads::Threads)

# src/steer: the steering runner: controllers, episodes steered through the FFN hook, evaluation
# files (core, model, sim, vla).
add_library(interp_steer STATIC
  src/steer/controller.cpp
  src/steer/runner.cpp
  src/steer/eval-file.cpp
  src/steer/paper-table.cpp
  src/steer/selection.cpp
  src/steer/rl.cpp)
target_link_libraries(interp_steer PUBLIC interp_steer_metrics interp_ppo interp_vla PRIVATE interp_dist Threads::Threads)

# ui/: the Dear ImGui workbench (core, interp, embeddings). Dear ImGui 1.86 from libimgui-dev, whose
# static library carries the GLFW, OpenGL2 and OpenGL3 backends; OSMesa before GL on the link line
# so that the headless renderer's GL calls reach OSMesa.
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
pkg_check_modules(GLFW REQUIRED IMPORTED_TARGET glfw3)
pkg_check_modules(GL REQUIRED IMPORTED_TARGET gl)
add_library(interp_ui STATIC
  ui/state.cpp
  ui/workspace.cpp
  ui/script.cpp
  ui/input-queue.cpp
  ui/panels.cpp
  ui/workbench.cpp
  ui/backend.cpp
  ui/backend-osmesa.cpp
  ui/backend-glfw.cpp)
target_include_directories(interp_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(interp_ui PUBLIC interp_neurons PkgConfig::IMGUI PRIVATE PkgConfig::OSMESA PkgConfig::GLFW PkgConfig::GL)

# src/cli: the interp executable, one thin file per subcommand.
add_executable(interp
  src/cli/main.cpp
  src/cli/args.cpp
  src/cli/inspect.cpp
  src/cli/synth.cpp
  src/cli/project.cpp
  src/cli/match.cpp
  src/cli/filter.cpp
  src/cli/index.cpp
  src/cli/forward.cpp
  src/cli/report.cpp
  src/cli/sim.cpp
  src/cli/train-policy.cpp
  src/cli/eval.cpp
  src/cli/train-rl.cpp
  src/cli/ui.cpp)
target_link_libraries(interp PRIVATE interp_dist interp_neurons interp_reports interp_sim interp_vla interp_steer interp_ui CLI11::CLI11)

add_subdirectory(bench)

if(INTERP_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
