# interp_core: errors, mapped files, safetensors, JSON files and fields, progress, atomic writes,
# the BF16 GEMM, PNG, statistics (system libraries only).
add_library(interp_core STATIC
  error.cpp
  mapped-file.cpp
  dtype.cpp
  safetensors.cpp
  atomic-file.cpp
  json-file.cpp
  json-fields.cpp
  progress.cpp
  hash.cpp
  gemm-bf16.cpp
  png.cpp
  stats.cpp)
target_include_directories(interp_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(interp_core PUBLIC nlohmann_json::nlohmann_json Threads::Threads PRIVATE PkgConfig::XXHASH PkgConfig::STB)
