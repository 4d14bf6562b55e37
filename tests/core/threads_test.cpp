// parallel_for (core/threads.h): a block that throws reaches the caller as the same exception on
// any number of threads, after every worker has stopped, and no more blocks are handed out.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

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
