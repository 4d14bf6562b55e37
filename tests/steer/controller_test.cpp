// The steering controllers against sequences computed by hand.
#include <doctest/doctest.h>

#include <vector>

#include "helpers.h"
#include "src/steer/controller.h"

using namespace interp::steer;

namespace {

// alpha of every call for `values` against `target` (three neurons, all set to the same scalar).
std::vector<double> run(Controller& c, double target, const std::vector<double>& values) {
    std::vector<double> out;
    const std::vector<float> activations(3, 0.5f);
    for (size_t t = 0; t < values.size(); ++t) {
        std::vector<float> alpha(3, -1.0f);
        REQUIRE(c.control({values[t], target, activations, static_cast<int>(t), 100}, alpha));
        CHECK(alpha[0] == alpha[1]);
        CHECK(alpha[1] == alpha[2]);
        out.push_back(alpha[0]);
    }
    return out;
}

}  // namespace

TEST_CASE("steer/pid: alpha follows K_P e + K_I (windowed sum of e) + K_D (e - e_prev), clamped to [0, 20]") {
    PidParams p;  // K_P 4, K_I 0.5, K_D 1, [0, 20]
    p.window = 3;
    PidController pid(p);
    // target 1: errors 0.5, 0.8, 0.1, 6, -0.5, 0
    const std::vector<double> values = {0.5, 0.2, 0.9, -5.0, 1.5, 1.0};
    // By hand:  t0: 2 + 0.25 + 0 (no previous error: D = 0)             = 2.25
    //           t1: 3.2 + 0.5*1.3 + 0.3                                   = 4.15
    //           t2: 0.4 + 0.5*1.4 - 0.7                                   = 0.40
    //           t3: 24 + 0.5*(0.8+0.1+6) + 5.9 = 33.35, clamped           = 20
    //           t4: -2 + 0.5*(0.1+6-0.5) - 6.5 = -5.7, clamped (0.5 left the window) = 0
    //           t5: 0 + 0.5*(6-0.5+0) + 0.5                               = 3.25
    const std::vector<double> expected = {2.25, 4.15, 0.40, 20.0, 0.0, 3.25};
    const std::vector<double> got = run(pid, 1.0, values);
    REQUIRE(got.size() == expected.size());
    for (size_t t = 0; t < got.size(); ++t) CHECK(got[t] == doctest::Approx(expected[t]).epsilon(1e-6));

    // reset forgets the history: the first call again has no integral beyond itself and no derivative
    pid.reset();
    CHECK(run(pid, 1.0, {0.5})[0] == doctest::Approx(2.25));

    // the default window (20) keeps all six errors: t5 = 0 + 0.5*(0.5+0.8+0.1+6-0.5+0) + 0.5 = 3.95
    PidController wide{PidParams{}};
    CHECK(run(wide, 1.0, values)[5] == doctest::Approx(3.95));
    // gains and the ceiling are the caller's
    PidParams proportional{1.0, 0.0, 0.0, 0.0, 2.5, 5};
    PidController p_only(proportional);
    const std::vector<double> clipped = run(p_only, 1.0, values);
    CHECK(clipped[1] == doctest::Approx(0.8));
    CHECK(clipped[3] == doctest::Approx(2.5));
    CHECK(clipped[4] == doctest::Approx(0.0));
}

TEST_CASE("steer/pid: a window under one step or an empty range is refused") {
    PidParams p;
    p.window = 0;
    CHECK(test::error_of([&] { PidController c(p); }).find("window") != std::string::npos);
    p = PidParams{};
    p.lo = 5, p.hi = 1;
    CHECK(test::error_of([&] { PidController c(p); }).find("range") != std::string::npos);
}

TEST_CASE("steer/static and none: alpha = C every step, and none leaves the hook off") {
    StaticController fixed(7.5);
    for (double a : run(fixed, 0.3, {0.1, 0.9, 0.2})) CHECK(a == 7.5);
    NoSteering none;
    std::vector<float> alpha(2, 3.0f);
    const std::vector<float> activations(2, 0.0f);
    CHECK_FALSE(none.control({0.1, 0.2, activations, 0, 10}, alpha));
    CHECK(alpha[0] == 3.0f);
}
