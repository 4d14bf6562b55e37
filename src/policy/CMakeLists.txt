# interp_policy: the embedded VLA's training core: operations with hand-written backward passes,
# the trainable LLaMA with its observation projector, AdamW, HF-layout checkpoints (core, model).
add_library(interp_policy STATIC
  ops.cpp
  network.cpp
  optimizer.cpp
  network-file.cpp)
target_link_libraries(interp_policy PUBLIC interp_core interp_model PRIVATE ${BLAS_LIBRARIES})
