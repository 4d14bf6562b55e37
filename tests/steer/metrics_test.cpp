// CTRL-STEER's metrics on a constructed episode, against values computed by hand; the bootstrap's
// intervals against cases whose bootstrap distribution is known exactly; paired differences,
// random control sets and the set's rank among them.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "src/core/stats.h"
#include "src/steer/eval-summary.h"
#include "src/steer/metrics.h"
#include "src/steer/selection.h"

using namespace interp::steer;
using interp::Bootstrap;
using interp::Interval;

TEST_CASE("steer/metrics: mean, 95th percentile, AAT, speed and SAT of a constructed episode") {
    const std::vector<double> heights = {0.1, 0.3, 0.25, 0.2}, speeds = {10, 25, 30, 20};
    const EpisodeMetrics m = episode_metrics(heights, speeds, true, 0.05, 0.2275);
    CHECK(m[Metric::height_mean] == doctest::Approx(0.2125));
    // sorted 0.1 0.2 0.25 0.3, rank 0.95 * 3 = 2.85: 0.25 + 0.85 * 0.05
    CHECK(m[Metric::height_p95] == doctest::Approx(0.2925));
    // (0.3 - 0.2275 + 0.25 - 0.2275) * 0.05 s
    CHECK(m[Metric::aat] == doctest::Approx(0.00475));
    CHECK(m[Metric::speed_mean] == doctest::Approx(21.25));
    // only 25 and 30 are above 20 (20 itself is not): (5 + 10) / 2
    CHECK(m[Metric::sat] == doctest::Approx(7.5));
    CHECK(m.success());

    const EpisodeMetrics slow = episode_metrics(heights, std::vector<double>{5, 10}, false, 0.05, 0.2275);
    CHECK(slow[Metric::sat] == 0.0);  // no step above 20 cm/s
    CHECK_FALSE(slow.success());
}

TEST_CASE("steer/metrics: per-axis moves, commands and the hook's effect in mm per step") {
    EpisodeMetrics m;
    // 4 steps moving +3 mm/step in x and -1 mm/step in z
    const std::vector<double> positions = {0.100, 0.2, 0.30, 0.103, 0.2, 0.299, 0.106, 0.2, 0.298, 0.109, 0.2, 0.297};
    const std::vector<double> commands = {0.004, 0, -0.001, 0.002, 0, -0.001, 0.004, 0.001, -0.001, 0.002, 0.001, -0.001};
    const std::vector<double> hook = {0.002, 0, 0, 0.004, 0, 0};  // two steered steps
    add_axis_metrics(m, positions, commands, hook);
    CHECK(m[Metric::move_x] == doctest::Approx(3.0));
    CHECK(m[Metric::move_y] == doctest::Approx(0.0));
    CHECK(m[Metric::move_z] == doctest::Approx(-1.0));
    CHECK(m[Metric::command_x] == doctest::Approx(3.0));
    CHECK(m[Metric::command_y] == doctest::Approx(0.5));
    CHECK(m[Metric::command_z] == doctest::Approx(-1.0));
    CHECK(m[Metric::hook_x] == doctest::Approx(3.0));
    CHECK(m[Metric::hook_z] == 0.0);
    EpisodeMetrics none;
    add_axis_metrics(none, {}, {}, {});
    CHECK(none[Metric::move_x] == 0.0);
    CHECK(none[Metric::hook_y] == 0.0);
}

TEST_CASE("steer/metrics: summaries are mean and sample std across episodes, each episode weighing the same") {
    EpisodeMetrics a, b, c;
    a[Metric::height_mean] = 0.1, b[Metric::height_mean] = 0.2, c[Metric::height_mean] = 0.6;
    a[Metric::success] = 1, c[Metric::success] = 1;
    const std::vector<EpisodeMetrics> episodes = {a, b, c};
    const MetricsSummary s = summarize(episodes);
    CHECK(s.episodes == 3);
    CHECK(s[Metric::height_mean].mean == doctest::Approx(0.3));
    // deviations -0.2, -0.1, 0.3: sqrt(0.14 / 2)
    CHECK(s[Metric::height_mean].std == doctest::Approx(std::sqrt(0.07)));
    CHECK(s.success_rate() == doctest::Approx(2.0 / 3.0));
    CHECK(summarize(std::vector<EpisodeMetrics>{a}).values[1].std == 0.0);
    CHECK(summarize(std::vector<EpisodeMetrics>{a})[Metric::height_mean].ci.lo == doctest::Approx(0.1));
    CHECK(summarize(std::vector<EpisodeMetrics>{}).episodes == 0);
}

TEST_CASE("core/stats: the bootstrap's interval against exactly known bootstrap distributions") {
    // {0, 1}: the resample means are 0, 1/2, 1 with chances 1/4, 1/2, 1/4, so the 2.5th and
    // 97.5th percentiles of 2000 of them are 0 and 1.
    const std::vector<double> two = {0, 1};
    const Interval i2 = interp::bootstrap_mean_intervals(two, 1, {7, 2000, 0.95})[0];
    CHECK(i2.lo == 0.0);
    CHECK(i2.hi == 1.0);
    // {1, 2, 3}: 27 equally likely resamples, sums 3..9 with counts 1, 3, 6, 7, 6, 3, 1. P(mean <= 1)
    // = 1/27 < 5% < P(mean <= 4/3) = 4/27, so the 90% interval is [4/3, 8/3].
    const std::vector<double> three = {1, 2, 3};
    const Interval i3 = interp::bootstrap_mean_intervals(three, 1, {11, 2000, 0.90})[0];
    CHECK(i3.lo == doctest::Approx(4.0 / 3.0));
    CHECK(i3.hi == doctest::Approx(8.0 / 3.0));
    // constant data: a point
    const std::vector<double> same = {0.25, 0.25, 0.25, 0.25};
    const Interval i4 = interp::bootstrap_mean_intervals(same, 1, {})[0];
    CHECK(i4.lo == 0.25);
    CHECK(i4.hi == 0.25);
}

TEST_CASE("core/stats: the bootstrap is reproducible, joint over columns, and covers the mean about 95% of the time") {
    std::mt19937_64 rng(42);
    std::normal_distribution<double> normal(1.0, 2.0);
    int covered = 0;
    const int datasets = 300;
    for (int d = 0; d < datasets; ++d) {
        std::vector<double> rows;
        for (int i = 0; i < 40; ++i) rows.push_back(normal(rng)), rows.push_back(3.0);
        const std::vector<Interval> a = interp::bootstrap_mean_intervals(rows, 2, {static_cast<uint64_t>(d), 1000, 0.95});
        const std::vector<Interval> b = interp::bootstrap_mean_intervals(rows, 2, {static_cast<uint64_t>(d), 1000, 0.95});
        REQUIRE(a[0].lo == b[0].lo);
        REQUIRE(a[0].hi == b[0].hi);
        REQUIRE(a[1].lo == 3.0);  // the constant column
        covered += a[0].contains(1.0);
    }
    // 95% nominal; the percentile bootstrap at n = 40 runs a little under it. 300 datasets: std 1.3 points.
    CHECK(covered >= 0.90 * datasets);
    CHECK(covered <= 0.99 * datasets);
}

TEST_CASE("steer/metrics: a paired difference removes what both runs of an episode share") {
    // Episodes differ a lot from each other, but steering adds exactly 0.05 m to each: the
    // unpaired intervals overlap, the paired difference is the point 0.05.
    std::vector<EpisodeMetrics> base(10), steered(10);
    for (int i = 0; i < 10; ++i) {
        base[i][Metric::height_mean] = 0.1 * i;
        steered[i][Metric::height_mean] = 0.1 * i + 0.05;
    }
    const MetricsSummary d = paired_difference(steered, base);
    CHECK(d.episodes == 10);
    CHECK(d[Metric::height_mean].mean == doctest::Approx(0.05));
    CHECK(d[Metric::height_mean].ci.lo == doctest::Approx(0.05));
    CHECK(d[Metric::height_mean].ci.hi == doctest::Approx(0.05));
    CHECK(summarize(steered)[Metric::height_mean].ci.lo < summarize(base)[Metric::height_mean].ci.hi);
}

TEST_CASE("steer/summary: rows pair each method with unsteered by (task, seed), and rank the set among its controls") {
    auto record = [](const char* method, int control, int64_t task, uint64_t seed, double height) {
        EpisodeRecord r{"goal", method, "t", control, task, seed, {}};
        r.metrics[Metric::height_mean] = height;
        return r;
    };
    std::vector<EpisodeRecord> episodes;
    for (uint64_t seed = 0; seed < 4; ++seed) {
        episodes.push_back(record("unsteered", -1, 0, seed, 0.1 * seed));
        episodes.push_back(record("C=20", -1, 0, seed, 0.1 * seed + 0.3));  // the set: +0.3
        for (int c = 0; c < 3; ++c) episodes.push_back(record("C=20", c, 0, seed, 0.1 * seed + 0.1 * c));  // +0, +0.1, +0.2
    }
    episodes.push_back(record("C=20", -1, 1, 9, 5.0));  // a task the unsteered run lacks: not paired
    const std::vector<SummaryRow> rows = summarize_episodes(episodes, true);
    REQUIRE(rows.size() == 2 + 3 + 3 * 2);  // unsteered (+1 task row), the set (+2), 3 controls (+1 each)
    const SummaryRow& set = rows[2];
    CHECK(set.method == "C=20");
    CHECK(set.control == -1);
    CHECK(set.task == -1);
    CHECK(set.metrics.episodes == 5);
    CHECK(set.pairs == 4);
    CHECK(set.paired[Metric::height_mean].mean == doctest::Approx(0.3));
    CHECK(rows[0].pairs == 0);  // unsteered is the reference
    const std::vector<NullComparison> null = compare_to_controls(rows);
    REQUIRE(null.size() == kMetricCount);
    const NullComparison& h = null[static_cast<int>(Metric::height_mean)];
    CHECK(h.paired);
    CHECK(h.set_effect == doctest::Approx(0.3));
    REQUIRE(h.null_effects.size() == 3);
    CHECK(h.null_effects[2] == doctest::Approx(0.2));
    CHECK(h.rank == 1);
    CHECK(h.p_upper == doctest::Approx(0.25));  // (1 + 0) / 4
    CHECK(h.p_lower == doctest::Approx(1.0));   // (1 + 3) / 4
}

TEST_CASE("steer/selection: control sets match the set's size per layer, never hold its neurons, and are reproducible") {
    const std::vector<interp::model::NeuronId> set = {{0, 3}, {0, 5}, {2, 7}, {3, 1}, {3, 2}, {3, 9}};
    const auto a = draw_control_sets(set, 16, 50, 123);
    const auto b = draw_control_sets(set, 16, 10, 123);
    REQUIRE(a.size() == 50);
    for (size_t i = 0; i < b.size(); ++i) CHECK(a[i] == b[i]);  // the first sets of any count are the same
    CHECK(draw_control_sets(set, 16, 1, 124)[0] != a[0]);
    std::set<interp::model::NeuronId> members(set.begin(), set.end());
    for (const auto& control : a) {
        REQUIRE(control.size() == set.size());
        CHECK(std::is_sorted(control.begin(), control.end()));
        CHECK(std::adjacent_find(control.begin(), control.end()) == control.end());
        int per_layer[4] = {};
        for (const auto& n : control) {
            CHECK_FALSE(members.count(n));
            CHECK(n.index >= 0);
            CHECK(n.index < 16);
            ++per_layer[n.layer];
        }
        CHECK(per_layer[0] == 2);
        CHECK(per_layer[1] == 0);
        CHECK(per_layer[2] == 1);
        CHECK(per_layer[3] == 3);
    }
    CHECK_THROWS_WITH(draw_control_sets(set, 5, 1, 0), "controls: layer 3 has 2 neurons outside the set, too few for a random set of 3");
}
