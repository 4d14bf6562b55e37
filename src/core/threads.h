// The one way work is spread over cores: parallel_for hands out [begin, end) ranges in fixed-size
// blocks to `threads` workers. Which thread runs a block varies; what a block computes must not.
// A block that throws stops the hand-out: the workers finish the blocks they hold, are joined, and
// the exception of the earliest failing block is rethrown on the calling thread. Blocks are handed
// out in order, so every block before it has run: that is the block one thread would have failed
// on, and a failure reads the same on any number of threads (an exception escaping a std::thread
// would call std::terminate instead).
//
// The workers are kept between calls (a pool, grown on demand, never shrunk) and spin a moment
// after each job before they sleep. A model's forward pass is hundreds of short calls back to
// back; a new thread for each, or one woken from sleep, found its core idle and took 0.5-1.4 ms
// to start on this project's 2-core virtual machines (a bf16 vision tower ran about 10% faster
// without those waits). A call
// made while the pool is busy (from inside a block, or from another thread) gets threads of its
// own, as every call did before.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace interp::inline core {

namespace detail {
// Runs task(context) on `helpers` pool threads and on the caller, returning once every run has.
// False, and nothing run, when the pool is already in use. `task` must not throw.
bool run_on_pool(int helpers, void (*task)(void*), void* context);
}  // namespace detail

// The cores this process may run on: those of its CPU affinity (a launcher or a container may
// have bound it to a few), or its share of them once limit_cores() has been called. At least 1.
int available_cores();
// Sets the most available_cores() returns to `cores` (at least 1; never above the affinity's):
// dist::init does so for a rank that shares its cores with other ranks of the same host.
void limit_cores(int cores);

// The threads each of `at_once` jobs running side by side (episodes of a farm) may use for work of
// its own, such as a model's forward passes: every core for a lone job, one each otherwise. Jobs
// side by side with threads of their own would find the pool busy and start new threads on every
// call, and would race on OpenBLAS's process-wide thread count.
inline int threads_each(int64_t at_once) { return at_once <= 1 ? available_cores() : 1; }

// Cores to use when the user gives 0 ("all of them").
inline int thread_count(int requested) { return requested > 0 ? requested : available_cores(); }

// Runs fn(begin, end) over [0, n) in blocks of `block`, on `threads` threads (the caller's among them).
// Rethrows the exception of the earliest block that threw, after every worker has stopped.
template <typename Fn>
void parallel_for(int64_t n, int64_t block, int threads, Fn&& fn) {
    if (n <= 0) return;
    block = std::max<int64_t>(1, block);
    const int64_t blocks = (n + block - 1) / block;
    const int workers = static_cast<int>(std::min<int64_t>(std::max(1, threads), blocks));
    std::atomic<int64_t> next{0};
    std::exception_ptr error;
    int64_t error_block = blocks;
    std::mutex error_mutex;
    auto work = [&] {
        for (int64_t b; (b = next.fetch_add(1)) < blocks;) {
            try {
                fn(b * block, std::min(n, (b + 1) * block));
            } catch (...) {
                next = blocks;  // hand out no more blocks
                std::lock_guard<std::mutex> lock(error_mutex);
                if (b < error_block) error = std::current_exception(), error_block = b;
                return;
            }
        }
    };
    if (workers == 1) {
        work();
    } else if (!detail::run_on_pool(workers - 1, [](void* w) { (*static_cast<decltype(work)*>(w))(); }, &work)) {
        std::vector<std::thread> own;
        for (int t = 1; t < workers; ++t) own.emplace_back(work);
        work();
        for (auto& t : own) t.join();
    }
    if (error) std::rethrow_exception(error);
}

}  // namespace interp::core
