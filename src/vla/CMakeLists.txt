# interp_vla: the embedded vision-free VLA on top of the policy network: the observation encoding,
# the action grammar, the prompt layout, demonstrations, training and the acting policy; and
# OpenVLA acting on a frame (core, model, policy, sim, vision).
add_library(interp_vla STATIC
  observation.cpp
  grammar.cpp
  prompt.cpp
  policy.cpp
  demos.cpp
  train.cpp
  openvla.cpp
  policy-model.cpp)
target_link_libraries(interp_vla PUBLIC interp_core interp_model interp_policy interp_sim interp_vision)
