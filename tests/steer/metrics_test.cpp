// CTRL-STEER's metrics on a constructed episode, against values computed by hand.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "src/steer/metrics.h"

using namespace interp::steer;

TEST_CASE("steer/metrics: mean, 95th percentile, AAT, speed and SAT of a constructed episode") {
    const std::vector<double> heights = {0.1, 0.3, 0.25, 0.2}, speeds = {10, 25, 30, 20};
    const EpisodeMetrics m = episode_metrics(heights, speeds, true, 0.05, 0.2275);
    CHECK(m.height_mean == doctest::Approx(0.2125));
    // sorted 0.1 0.2 0.25 0.3, rank 0.95 * 3 = 2.85: 0.25 + 0.85 * 0.05
    CHECK(m.height_p95 == doctest::Approx(0.2925));
    // (0.3 - 0.2275 + 0.25 - 0.2275) * 0.05 s
    CHECK(m.aat == doctest::Approx(0.00475));
    CHECK(m.speed_mean == doctest::Approx(21.25));
    // only 25 and 30 are above 20 (20 itself is not): (5 + 10) / 2
    CHECK(m.sat == doctest::Approx(7.5));
    CHECK(m.success);

    const EpisodeMetrics slow = episode_metrics(heights, std::vector<double>{5, 10}, false, 0.05, 0.2275);
    CHECK(slow.sat == 0.0);  // no step above 20 cm/s
    CHECK_FALSE(slow.success);
}

TEST_CASE("steer/metrics: summaries are mean and sample std across episodes, each episode weighing the same") {
    EpisodeMetrics a, b, c;
    a.height_mean = 0.1, b.height_mean = 0.2, c.height_mean = 0.6;
    a.success = true, c.success = true;
    const std::vector<EpisodeMetrics> episodes = {a, b, c};
    const MetricsSummary s = summarize(episodes);
    CHECK(s.episodes == 3);
    CHECK(s.height_mean.mean == doctest::Approx(0.3));
    // deviations -0.2, -0.1, 0.3: sqrt(0.14 / 2)
    CHECK(s.height_mean.std == doctest::Approx(std::sqrt(0.07)));
    CHECK(s.success_rate == doctest::Approx(2.0 / 3.0));
    CHECK(summarize(std::vector<EpisodeMetrics>{a}).height_mean.std == 0.0);
    CHECK(summarize(std::vector<EpisodeMetrics>{}).episodes == 0);
}
