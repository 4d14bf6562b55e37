#include "core/error.h"

#include <cstdio>

namespace interp {

void warn(const std::string& message) {
    std::fprintf(stderr, "interp: warning: %s\n", message.c_str());
}

}  // namespace interp
