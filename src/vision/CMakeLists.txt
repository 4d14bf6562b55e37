# interp_vision: OpenVLA's image path: Pillow's resize and the towers' normalisation, the
# ViT towers of its fused vision backbone read from the checkpoint's mapping, and the projector
# (core, model).
add_library(interp_vision STATIC
  image.cpp
  vit.cpp
  openvla-vision.cpp)
target_link_libraries(interp_vision PUBLIC interp_core interp_model PRIVATE ${BLAS_LIBRARIES})
