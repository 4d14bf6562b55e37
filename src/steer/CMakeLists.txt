# interp_steer: CTRL-STEER's metrics, controllers (static, PID, PPO), the steering runner, eval
# files (written and read), the paper table, RL training, the set-and-task selection (core, dist,
# model, policy, sim, vla, interp for a set's neuron ids; Eigen for PPO's orthogonal init).
add_library(interp_steer STATIC
  metrics.cpp
  pid-tune.cpp
  eval-summary.cpp
  eval-read.cpp
  ppo.cpp
  controller.cpp
  runner.cpp
  eval-file.cpp
  paper-table.cpp
  selection.cpp
  controller-spec.cpp
  reproduce.cpp
  evidence.cpp
  evidence-read.cpp
  evidence-frames.cpp
  rl.cpp)
target_link_libraries(interp_steer PUBLIC interp_core interp_dist interp_model interp_policy interp_sim interp_vla interp
  PRIVATE Eigen3::Eigen)
