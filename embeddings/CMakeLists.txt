# interp_embeddings: neuron-embedding search, exact and approximate (core, dist).
# hnswlib is header-only and defines non-inline functions: only neuron-index.cpp includes it.
find_path(HNSWLIB_INCLUDE_DIR hnswlib/hnswlib.h REQUIRED)
add_library(interp_embeddings STATIC
  mixture-search.cpp
  neuron-index.cpp
  neuron-search.cpp
  recall.cpp)
target_include_directories(interp_embeddings PRIVATE ${HNSWLIB_INCLUDE_DIR})
target_link_libraries(interp_embeddings PUBLIC interp_core interp_dist PRIVATE ${BLAS_LIBRARIES})
