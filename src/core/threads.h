// The one way work is spread over cores: parallel_for hands out [begin, end) ranges in fixed-size
// blocks to `threads` workers. Which thread runs a block varies; what a block computes must not.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace interp {

// Cores to use when the user gives 0 ("all of them").
inline int thread_count(int requested) {
    return requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Runs fn(begin, end) over [0, n) in blocks of `block`, on `threads` threads (the caller's among them).
template <typename Fn>
void parallel_for(int64_t n, int64_t block, int threads, Fn&& fn) {
    if (n <= 0) return;
    block = std::max<int64_t>(1, block);
    const int64_t blocks = (n + block - 1) / block;
    const int workers = static_cast<int>(std::min<int64_t>(std::max(1, threads), blocks));
    std::atomic<int64_t> next{0};
    auto work = [&] {
        for (int64_t b; (b = next.fetch_add(1)) < blocks;) fn(b * block, std::min(n, (b + 1) * block));
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < workers; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
}

}  // namespace interp
