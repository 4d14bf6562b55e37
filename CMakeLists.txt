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

find_package(mujoco CONFIG REQUIRED)
# Debian's mujoco config names /usr/include/libqhull_r, which only libqhull-dev provides; the
# headers we use live under /usr/include/mujoco.
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES /usr/include)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
if(INTERP_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
endif()

# One library per folder, each in its folder's CMakeLists.txt, in the layers' order (docs/DESIGN.md,
# "Layers"): a folder links exactly the libraries of the folders it includes, which
# tests/check-layers.py checks. Every include names its file from the repository root
# ("src/core/error.h", "interp/match.h").
add_subdirectory(src/core)
add_subdirectory(src/dist)
add_subdirectory(src/model)
add_subdirectory(src/policy)
add_subdirectory(src/vision)
add_subdirectory(src/sim)
add_subdirectory(embeddings)
add_subdirectory(interp libinterp)  # build/interp is the executable
add_subdirectory(src/vla)
add_subdirectory(src/steer)
add_subdirectory(reports)
add_subdirectory(ui)
add_subdirectory(src/cli)

add_subdirectory(bench)

if(INTERP_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
