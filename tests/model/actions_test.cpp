#include "src/model/actions.h"

#include <cmath>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"

using namespace interp;
using namespace interp::model;

TEST_CASE("actions: OpenVLA's 256 action tokens are the last ids of the 32000-piece vocabulary") {
    ActionTokenizer a(32000);
    CHECK(a.first_token() == 31744);
    CHECK(a.token_of(-1.0) == 31999);
    CHECK(a.token_of(1.0) == 31744);
    CHECK(a.token_of(-7.0) == 31999);  // clipped
    CHECK(a.value_of(31999) == doctest::Approx(-1.0 + 1.0 / 255));
    CHECK(a.value_of(31744) == doctest::Approx(1.0 - 1.0 / 255));  // bin index clipped to 254
    CHECK(a.value_of(31745) == doctest::Approx(1.0 - 1.0 / 255));
    for (double x = -0.999; x < 1.0; x += 0.0137) {
        const int64_t t = a.token_of(x);
        CHECK(t >= 31744);
        CHECK(t < 32000);
        CHECK(std::abs(a.value_of(t) - x) <= 1.0 / 255 + 1e-12);  // within half a bin
    }
}

TEST_CASE("actions: un-normalisation reads norm_stats from the model's config") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layout = SynthLayout::openvla;
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    const ActionStats s = action_stats(ck, "");  // synth writes one dataset, q01 -0.5 and q99 0.5
    REQUIRE(s.q01.size() == 7);
    CHECK(s.q01[2] == -0.5);
    CHECK(s.q99[2] == 0.5);
    CHECK(ActionTokenizer::for_checkpoint(ck).first_token() == 512 - 256);
    CHECK(test::error_of([&] { action_stats(ck, "bridge"); }).find("norm_stats has no dataset 'bridge'") != std::string::npos);
}

TEST_CASE("actions: un-normalisation maps [-1, 1] onto each dimension's own q01..q99 where the mask is set") {
    // Asymmetric, different in every dimension, and two datasets, as OpenVLA's config has them:
    // a sign or offset error, or statistics taken from the wrong dimension or dataset, shows.
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layout = SynthLayout::openvla;
    test::synth(dir / "m", p);
    nlohmann::json config = nlohmann::json::parse(test::read_file(dir / "m" / "config.json"));
    config["norm_stats"] = {
        {"bridge_orig", {{"action", {{"q01", {-0.02, -0.13, 0.05, -0.3, -0.7, 1.2, 0.0}},
                                     {"q99", {0.03, 0.21, 0.4, 0.1, 0.9, 2.0, 1.0}},
                                     {"mask", {true, true, true, true, true, true, false}}}}}},
        {"fractal", {{"action", {{"q01", std::vector<double>(7, -9.0)}, {"q99", std::vector<double>(7, 9.0)}}}}}};
    test::write_file(dir / "m" / "config.json", config.dump());
    Checkpoint ck((dir / "m").string());
    CHECK(test::error_of([&] { action_stats(ck, ""); }).find("norm_stats has several datasets") != std::string::npos);
    const ActionStats s = action_stats(ck, "bridge_orig");
    // a' = q01 + (a + 1) / 2 * (q99 - q01), worked out by hand per dimension.
    const auto a = unnormalize_action({-1.0, 1.0, 0.0, 0.5, -0.25, 0.2, 0.7}, s);
    REQUIRE(a.size() == 7);
    CHECK(a[0] == doctest::Approx(-0.02));  // a = -1 gives q01
    CHECK(a[1] == doctest::Approx(0.21));   // a = 1 gives q99
    CHECK(a[2] == doctest::Approx(0.225));  // a = 0 gives the midpoint, not 0
    CHECK(a[3] == doctest::Approx(0.0));    // -0.3 + 0.75 * 0.4
    CHECK(a[4] == doctest::Approx(-0.1));   // -0.7 + 0.375 * 1.6
    CHECK(a[5] == doctest::Approx(1.68));   // 1.2 + 0.6 * 0.8
    CHECK(a[6] == doctest::Approx(0.7));    // the gripper (mask false) is left as it is
    // Without a mask every dimension is un-normalised: -9 + 0.75 * 18.
    CHECK(unnormalize_action({0, 0, 0, 0, 0, 0, 0.5}, action_stats(ck, "fractal"))[6] == doctest::Approx(4.5));
    CHECK_FALSE(test::error_of([&] { unnormalize_action({0, 0}, s); }).empty());
}

TEST_CASE("actions: greedy and probability-weighted decoding over a token set") {
    const float logits[] = {0.0f, 2.0f, 1.0f, 5.0f, 1.0f};
    CHECK(decode_greedy(logits, {0, 1, 2, 4}) == 1);
    CHECK(decode_greedy(logits, {3}) == 3);
    // softmax over {1, 2}: weights e^2 / (e^2 + e^1) and e^1 / (e^2 + e^1).
    const double w1 = std::exp(2.0) / (std::exp(2.0) + std::exp(1.0));
    CHECK(decode_expected(logits, {1, 2}, {10.0, 20.0}) == doctest::Approx(10.0 * w1 + 20.0 * (1 - w1)));
}
