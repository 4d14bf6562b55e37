# interp: vocabulary projection, projection caches, concepts, matching, neuron sets and their
# ids, filtering (core, dist, embeddings, model).
add_library(interp STATIC
  projection.cpp
  projection-cache.cpp
  concepts.cpp
  match.cpp
  neuron-set.cpp
  neuron-hook.cpp
  filter.cpp
  reproduce.cpp
  attribution.cpp
  text-evidence.cpp)
target_link_libraries(interp PUBLIC interp_core interp_dist interp_embeddings interp_model PRIVATE ${BLAS_LIBRARIES})
target_compile_definitions(interp PRIVATE INTERP_CONCEPTS_DIR="${PROJECT_SOURCE_DIR}/concepts")
