#include "src/sim/mujoco-messages.h"

#include <mutex>
#include <string>

#include <mujoco/mujoco.h>

#include "src/core/error.h"

namespace interp::sim {

namespace {

void warning_handler(const char* message) { warn(cat("MuJoCo: ", message)); }

// MuJoCo requires that an error handler not return; it is called from C code compiled with
// unwind tables (MuJoCo's own Python bindings throw from here too), so the exception reaches the
// caller of the MuJoCo function, whose mjData is then not to be trusted.
[[noreturn]] void error_handler(const char* message) { fail("MuJoCo: ", message); }

}  // namespace

void mujoco_messages_install() {
    static std::once_flag once;
    std::call_once(once, [] {
        mju_user_warning = warning_handler;
        mju_user_error = error_handler;
    });
}

}  // namespace interp::sim
