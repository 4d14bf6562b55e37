# A standalone build of the safetensors parser under libFuzzer, AddressSanitizer and UBSan.
# Configured and run by run.sh with clang++; the main build (g++) does not include it.
cmake_minimum_required(VERSION 3.25)
project(interp_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(nlohmann_json 3 REQUIRED)
set(src ${CMAKE_CURRENT_SOURCE_DIR}/../../src)
add_executable(safetensors_fuzz
  safetensors_fuzz.cpp
  ${src}/core/safetensors.cpp
  ${src}/core/dtype.cpp
  ${src}/core/error.cpp
  ${src}/core/mapped-file.cpp
  ${src}/core/atomic-file.cpp)
target_include_directories(safetensors_fuzz PRIVATE ${src})
target_link_libraries(safetensors_fuzz PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(safetensors_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
target_link_options(safetensors_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# The candidates and neuron-set reader (interp/neuron-set.cpp) and the JSON parse before it.
add_executable(neuron-files_fuzz
  neuron-files_fuzz.cpp
  ${src}/../interp/neuron-set.cpp
  ${src}/core/json-file.cpp
  ${src}/core/error.cpp
  ${src}/core/atomic-file.cpp)
target_include_directories(neuron-files_fuzz PRIVATE ${src} ${src}/..)
target_link_libraries(neuron-files_fuzz PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(neuron-files_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
target_link_options(neuron-files_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)

# The workbench's session reader (ui/state.cpp) over a fixed candidates list.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SENTENCEPIECE REQUIRED IMPORTED_TARGET sentencepiece)
add_executable(ui-session_fuzz
  ui-session_fuzz.cpp
  ${src}/../ui/state.cpp
  ${src}/../interp/filter.cpp
  ${src}/../interp/neuron-set.cpp
  ${src}/model/tokenizer.cpp
  ${src}/core/json-file.cpp
  ${src}/core/error.cpp
  ${src}/core/atomic-file.cpp)
target_include_directories(ui-session_fuzz PRIVATE ${src} ${src}/..)
target_link_libraries(ui-session_fuzz PRIVATE nlohmann_json::nlohmann_json PkgConfig::SENTENCEPIECE)
target_compile_options(ui-session_fuzz PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
target_link_options(ui-session_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
