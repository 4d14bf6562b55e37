// The f32 dot product used by the engine and the searches: 16 independent lanes, which the
// compiler turns into vector code without -ffast-math (a single running sum would not vectorise).
#pragma once

#include <cstdint>

namespace interp::inline core {

inline float dot_f32(const float* a, const float* b, int64_t n) {
    float lanes[16] = {};
    int64_t i = 0;
    for (; i + 16 <= n; i += 16)
        for (int l = 0; l < 16; ++l) lanes[l] += a[i + l] * b[i + l];
    float s = 0;
    for (float l : lanes) s += l;
    for (; i < n; ++i) s += a[i] * b[i];
    return s;
}

}  // namespace interp::core
