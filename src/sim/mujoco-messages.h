// MuJoCo's own messages through interp's: its warnings (an unstable simulation, a full contact
// buffer) print as "interp: warning: MuJoCo: ..." on stderr, and its fatal errors throw
// interp::Error "MuJoCo: ...", instead of MuJoCo's defaults, which print to stdout, append to
// MUJOCO_LOG.TXT in the working directory and, for errors, exit the process.
#pragma once

namespace interp::sim {

// Installs the handlers (mju_user_warning, mju_user_error), once per process; Scene::load calls it
// before MuJoCo first runs, so every user of src/sim has them.
void mujoco_messages_install();

}  // namespace interp::sim
