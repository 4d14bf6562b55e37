#include "src/core/threads.h"

#include <chrono>
#include <deque>

#include <pthread.h>
#include <sched.h>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace interp::inline core::detail {

namespace {

// How long a worker (or the caller, waiting for them) spins before it sleeps: far longer than the
// gap between one call of a forward pass and the next, far shorter than any pause a person sees.
constexpr auto kSpin = std::chrono::microseconds(500);

inline void cpu_relax() {
#if defined(__x86_64__)
    _mm_pause();
#else
    std::this_thread::yield();
#endif
}

// Waits until value != seen: spinning for kSpin, then asleep in the kernel (a futex).
template <typename T>
T wait_while_equal(const std::atomic<T>& value, T seen) {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    for (int spins = 0;; ++spins) {
        const T now = value.load(std::memory_order_acquire);
        if (now != seen) return now;
        if (spins % 64 == 63) {
            if (std::chrono::steady_clock::now() > until) break;
            std::this_thread::yield();  // a thread with work waiting for this core goes first
        }
        cpu_relax();
    }
    for (;;) {
        value.wait(seen, std::memory_order_acquire);
        const T now = value.load(std::memory_order_acquire);
        if (now != seen) return now;
    }
}

class Pool {
public:
    bool run(int helpers, void (*task)(void*), void* context) {
        // A flag, not a mutex: the caller itself may ask again from inside its own block.
        if (busy_.exchange(true, std::memory_order_acquire)) return false;
        struct Release {
            std::atomic<bool>& busy;
            ~Release() { busy.store(false, std::memory_order_release); }
        } release{busy_};
        // A forked child has the pool but none of its threads: it runs on threads of its own.
        if (forked_.load(std::memory_order_relaxed)) return false;
        while (static_cast<int>(workers_.size()) < helpers) {
            Worker& w = workers_.emplace_back();
            try {
                std::thread([this, &w] { serve(w); }).detach();
            } catch (...) {  // no thread behind it: a later call would wait for it forever
                workers_.pop_back();
                throw;
            }
        }
        task_ = task;
        context_ = context;
        pending_.store(helpers, std::memory_order_relaxed);
        // Each seated worker's ticket moves on by one, so it always changes (a shared job number
        // could wrap onto an idle worker's old ticket). The ordering publishes task_ and context_,
        // and, sequentially consistent, comes before notify's check for a sleeping waiter.
        for (int i = 0; i < helpers; ++i) {
            workers_[i].ticket.fetch_add(1, std::memory_order_seq_cst);
            workers_[i].ticket.notify_one();
        }
        task(context);
        for (int left; (left = pending_.load(std::memory_order_acquire)) != 0;) wait_while_equal(pending_, left);
        return true;
    }

    Pool() {
        pthread_atfork(nullptr, nullptr, [] { forked_.store(true, std::memory_order_relaxed); });
    }

private:
    static inline std::atomic<bool> forked_{false};

    struct Worker {
        std::atomic<uint32_t> ticket{0};  // moves on by one for each job this worker is to run
    };

    void serve(Worker& w) {
        for (uint32_t done = 0;;) {
            done = wait_while_equal(w.ticket, done);
            task_(context_);
            if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
        }
    }

    std::atomic<bool> busy_{false};  // set by the one call using the pool
    std::deque<Worker> workers_;     // a deque: a worker's address never moves
    void (*task_)(void*) = nullptr;
    void* context_ = nullptr;
    std::atomic<int> pending_{0};    // helpers still running the current job
};

}  // namespace

bool run_on_pool(int helpers, void (*task)(void*), void* context) {
    static Pool* pool = new Pool;  // never destroyed: its workers still wait on it while the program exits
    return pool->run(helpers, task, context);
}

}  // namespace interp::core::detail

namespace interp::inline core {

namespace {
std::atomic<int> core_limit{0};  // 0: none set

int affinity_cores() {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
    return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}
}  // namespace

int available_cores() {
    static const int own = affinity_cores();
    const int limit = core_limit.load(std::memory_order_relaxed);
    return limit > 0 ? std::min(own, limit) : own;
}

void limit_cores(int cores) { core_limit.store(std::max(1, cores), std::memory_order_relaxed); }

}  // namespace interp::core
