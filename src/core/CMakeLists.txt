# interp_core: errors, mapped files, safetensors and GGUF, JSON files and fields, progress, atomic writes,
# the BF16 GEMM, PNG, statistics, provenance (system libraries only).
add_library(interp_core STATIC
  error.cpp
  mapped-file.cpp
  dtype.cpp
  safetensors.cpp
  gguf.cpp
  atomic-file.cpp
  json-file.cpp
  json-fields.cpp
  progress.cpp
  hash.cpp
  gemm-bf16.cpp
  threads.cpp
  vec-math.cpp
  png.cpp
  stats.cpp
  provenance.cpp
  json-diff.cpp
  ${CMAKE_BINARY_DIR}/generated/build-info.cpp)
target_include_directories(interp_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(interp_core PUBLIC nlohmann_json::nlohmann_json Threads::Threads PRIVATE PkgConfig::XXHASH PkgConfig::STB)

# The commit and tree state a binary is built from (src/core/provenance.h), looked at on every
# build; the generated file changes, and one file recompiles, only when they do.
add_custom_target(interp_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/build-info.cpp
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/build-info.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/build-info.cpp
  COMMENT "Recording the git commit of this build")
add_dependencies(interp_core interp_build_info)
