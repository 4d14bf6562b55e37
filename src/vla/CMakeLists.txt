# interp_vla: the embedded vision-free VLA on top of the policy network: the observation encoding,
# the action grammar, the prompt layout, demonstrations, training and the acting policy (core,
# model, policy, sim).
add_library(interp_vla STATIC
  observation.cpp
  grammar.cpp
  prompt.cpp
  policy.cpp
  demos.cpp
  train.cpp)
target_link_libraries(interp_vla PUBLIC interp_core interp_model interp_policy interp_sim)
