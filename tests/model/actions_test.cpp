#include "model/actions.h"

#include <cmath>

#include <doctest/doctest.h>

#include "helpers.h"

using namespace interp;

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

TEST_CASE("actions: un-normalisation uses q01/q99 where the mask is set, from the model's config") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layout = SynthLayout::openvla;
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    const ActionStats s = action_stats(ck, "");
    REQUIRE(s.q01.size() == 7);
    const auto a = unnormalize_action({1, 1, 1, -1, 0, 1, 1}, s);
    CHECK(a[0] == doctest::Approx(0.5));
    CHECK(a[3] == doctest::Approx(-0.5));
    CHECK(a[4] == doctest::Approx(0.0));
    CHECK(a[6] == doctest::Approx(1.0));  // the gripper is not un-normalised
    CHECK(ActionTokenizer::for_checkpoint(ck).first_token() == 512 - 256);
    CHECK(test::error_of([&] { action_stats(ck, "bridge"); }).find("norm_stats has no dataset 'bridge'") != std::string::npos);
}

TEST_CASE("actions: greedy and probability-weighted decoding over a token set") {
    const float logits[] = {0.0f, 2.0f, 1.0f, 5.0f, 1.0f};
    CHECK(decode_greedy(logits, {0, 1, 2, 4}) == 1);
    CHECK(decode_greedy(logits, {3}) == 3);
    // softmax over {1, 2}: weights e^2 / (e^2 + e^1) and e^1 / (e^2 + e^1).
    const double w1 = std::exp(2.0) / (std::exp(2.0) + std::exp(1.0));
    CHECK(decode_expected(logits, {1, 2}, {10.0, 20.0}) == doctest::Approx(10.0 * w1 + 20.0 * (1 - w1)));
}
