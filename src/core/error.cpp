#include "src/core/error.h"

#include <atomic>
#include <cstdio>

namespace interp::inline core {

namespace {
std::atomic<bool> warnings_shown{true};
}

void warn(const std::string& message) {
    if (warnings_shown) std::fprintf(stderr, "interp: warning: %s\n", message.c_str());
}

void show_warnings(bool shown) { warnings_shown = shown; }

}  // namespace interp::core
