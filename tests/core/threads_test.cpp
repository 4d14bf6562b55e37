// parallel_for (core/threads.h): a block that throws reaches the caller as the same exception on
// any number of threads, after every worker has stopped, and no more blocks are handed out; the
// workers are kept between calls, and calls from inside a block, from two threads or from a forked
// child still run; "every core" is the cores this process may run on.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "src/core/threads.h"

using interp::parallel_for;

TEST_CASE("threads: a failing block is rethrown on the caller, the earliest failing block's, whatever the thread count") {
    for (int threads : {1, 2, 4, 8}) {
        CAPTURE(threads);
        std::atomic<int64_t> ran{0};
        std::string caught;
        try {
            // Blocks 40 and 70 fail (of 100); one thread meets block 40 first, and so must any number.
            // Each block takes a millisecond, far longer than a throw takes to reach its catch.
            parallel_for(1000, 10, threads, [&](int64_t begin, int64_t) {
                ++ran;
                if (begin == 400 || begin == 700) throw std::runtime_error("block " + std::to_string(begin / 10));
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
            });
        } catch (const std::runtime_error& e) {
            caught = e.what();
        }
        CHECK(caught == "block 40");
        // The hand-out stops at the failure: about one block per other worker runs after it.
        CHECK(ran.load() >= 41);
        CHECK(ran.load() <= 41 + 2 * threads);
    }
}

TEST_CASE("threads: without a failure every block runs once") {
    std::atomic<int64_t> sum{0};
    parallel_for(12345, 100, 3, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) sum += i;
    });
    CHECK(sum.load() == 12345LL * 12344 / 2);
}

TEST_CASE("threads: the workers are kept between calls, and a call from inside a block or from another thread still runs") {
    // Back-to-back calls reuse the same threads: the pool, not a thread per call. A thread new to
    // a call would be in no earlier one (thread ids cannot tell: the system reuses them), so a
    // worker that took blocks in two calls shows the pool; on a loaded machine it may miss many.
    static thread_local int calls_here = 0, last_call = -1;
    const std::thread::id caller = std::this_thread::get_id();
    std::atomic<int> most_calls_on_a_worker{0};
    for (int call = 0; call < 200; ++call)
        parallel_for(4, 1, 2, [&](int64_t, int64_t) {
            if (last_call != call) last_call = call, ++calls_here;
            if (std::this_thread::get_id() != caller) most_calls_on_a_worker = std::max(most_calls_on_a_worker.load(), calls_here);
            std::this_thread::sleep_for(std::chrono::microseconds(50));  // so both threads take a block
        });
    CHECK(most_calls_on_a_worker.load() >= 2);

    // A call inside a block finds the pool busy and runs on threads of its own.
    std::atomic<int64_t> inner{0};
    parallel_for(8, 1, 3, [&](int64_t, int64_t) {
        parallel_for(100, 7, 2, [&](int64_t b, int64_t e) { inner += e - b; });
    });
    CHECK(inner.load() == 800);

    // Calls from two threads at once: each gets every block once.
    std::atomic<int64_t> a{0}, b{0};
    std::thread other([&] {
        for (int i = 0; i < 300; ++i) parallel_for(64, 4, 2, [&](int64_t s, int64_t e) { a += e - s; });
    });
    for (int i = 0; i < 300; ++i) parallel_for(64, 4, 2, [&](int64_t s, int64_t e) { b += e - s; });
    other.join();
    CHECK(a.load() == 300 * 64);
    CHECK(b.load() == 300 * 64);
}

TEST_CASE("threads: a forked child, which has the pool but not its threads, still runs every block") {
    std::atomic<int64_t> sum{0};
    auto count = [&](int64_t b, int64_t e) { sum += e - b; };
    parallel_for(100, 1, 2, count);  // the pool and its worker exist from here on
    const pid_t child = fork();
    REQUIRE(child >= 0);
    if (child == 0) {
        alarm(10);  // a hang ends the child with SIGALRM rather than the test run
        sum = 0;
        parallel_for(100, 1, 2, count);
        _exit(sum.load() == 100 ? 0 : 1);
    }
    int status = 0;
    REQUIRE(waitpid(child, &status, 0) == child);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
}

TEST_CASE("threads: every core means the cores this process may run on (nproc's count), or fewer once limited") {
    const int cores = interp::available_cores();
    CHECK(cores >= 1);
    CHECK(interp::thread_count(0) == cores);
    CHECK(interp::thread_count(3) == 3);
    FILE* nproc = popen("env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc", "r");  // nproc also heeds those two
    REQUIRE(nproc != nullptr);
    int counted = 0;
    CHECK(std::fscanf(nproc, "%d", &counted) == 1);
    pclose(nproc);
    CHECK(cores == counted);
    interp::limit_cores(1);
    CHECK(interp::thread_count(0) == 1);
    interp::limit_cores(cores + 100);  // a limit above what the process has changes nothing
    CHECK(interp::available_cores() == cores);
}
