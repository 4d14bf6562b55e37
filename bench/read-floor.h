// Shared by the benchmark programs whose floor is memory bandwidth: the median time for `threads`
// threads to read every byte of some mapped weights once (8-byte loads, summed so that the reads
// are not optimised away).
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include "bench/median.h"
#include "src/core/dtype.h"
#include "src/core/threads.h"
#include "src/model/checkpoint.h"

namespace bench {

inline double read_seconds(const std::vector<const interp::model::WeightView*>& views, int threads, int repeats) {
    volatile uint64_t sink = 0;
    return median_seconds(repeats, [&] {
        for (const interp::model::WeightView* w : views) {
            const int64_t n = static_cast<int64_t>(w->numel() * interp::dtype_size(w->dtype) / 8);
            interp::parallel_for(n, 1 << 16, threads, [&](int64_t s, int64_t e) {
                uint64_t acc = 0;
                for (int64_t i = s; i < e; ++i) {
                    uint64_t x;
                    std::memcpy(&x, w->data + 8 * i, 8);
                    acc += x;
                }
                sink = sink + acc;
            });
        }
    });
}

}  // namespace bench
