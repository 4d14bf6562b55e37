#include "src/steer/metrics.h"

#include <algorithm>
#include <cstdio>

#include "src/core/error.h"
#include "src/core/stats.h"

namespace interp::steer {

namespace {

constexpr MetricInfo kInfo[kMetricCount] = {
    {"success_rate", "", 2},   {"height_mean", "m", 3},    {"height_p95", "m", 3},     {"aat", "m·s", 3},
    {"speed_mean", "cm/s", 1}, {"sat", "cm/s", 1},         {"move_x_mm", "mm/step", 2}, {"move_y_mm", "mm/step", 2},
    {"move_z_mm", "mm/step", 2}, {"command_x_mm", "mm/step", 2}, {"command_y_mm", "mm/step", 2},
    {"command_z_mm", "mm/step", 2}, {"hook_x_mm", "mm/step", 2}, {"hook_y_mm", "mm/step", 2}, {"hook_z_mm", "mm/step", 2},
};

// The mean of each axis over 3-value steps, in mm.
std::array<double, 3> axis_means_mm(std::span<const double> xyz) {
    std::array<double, 3> m{};
    const size_t steps = xyz.size() / 3;
    for (size_t t = 0; t < steps; ++t)
        for (int a = 0; a < 3; ++a) m[a] += xyz[3 * t + a];
    for (double& v : m) v = steps ? 1e3 * v / static_cast<double>(steps) : 0.0;
    return m;
}

// Mean and std of each metric over `rows` (kMetricCount values per row) and the bootstrap's intervals.
MetricsSummary summarize_rows(const std::vector<double>& rows, const Bootstrap& bootstrap) {
    MetricsSummary s;
    s.episodes = static_cast<int>(rows.size() / kMetricCount);
    const std::vector<Interval> intervals = bootstrap_mean_intervals(rows, kMetricCount, bootstrap);
    std::vector<double> column(s.episodes);
    for (int m = 0; m < kMetricCount; ++m) {
        for (int i = 0; i < s.episodes; ++i) column[i] = rows[static_cast<size_t>(i) * kMetricCount + m];
        s.values[m] = {mean_of(column), sample_std(column), intervals[m]};
    }
    return s;
}

}  // namespace

const MetricInfo& metric_info(Metric metric) { return kInfo[static_cast<int>(metric)]; }

EpisodeMetrics episode_metrics(std::span<const double> heights, std::span<const double> speeds, bool success, double dt,
                               double height_threshold) {
    EpisodeMetrics m;
    m[Metric::success] = success ? 1.0 : 0.0;
    m[Metric::height_mean] = mean_of(heights);
    m[Metric::height_p95] = percentile_linear({heights.begin(), heights.end()}, 95);
    for (double h : heights) m[Metric::aat] += std::max(0.0, h - height_threshold) * dt;
    m[Metric::speed_mean] = mean_of(speeds);
    std::vector<double> above;
    for (double s : speeds)
        if (s > kSatThresholdCmS) above.push_back(s - kSatThresholdCmS);
    m[Metric::sat] = mean_of(above);
    return m;
}

void add_axis_metrics(EpisodeMetrics& metrics, std::span<const double> positions, std::span<const double> commands,
                      std::span<const double> hook_effects) {
    const size_t steps = positions.size() / 3;
    for (int a = 0; a < 3; ++a)
        metrics[axis_metric(Metric::move_x, a)] =
            steps > 1 ? 1e3 * (positions[3 * (steps - 1) + a] - positions[a]) / static_cast<double>(steps - 1) : 0.0;
    const std::array<double, 3> command = axis_means_mm(commands), hook = axis_means_mm(hook_effects);
    for (int a = 0; a < 3; ++a) {
        metrics[axis_metric(Metric::command_x, a)] = command[a];
        metrics[axis_metric(Metric::hook_x, a)] = hook[a];
    }
}

MetricsSummary summarize(std::span<const EpisodeMetrics> episodes, const Bootstrap& bootstrap) {
    std::vector<double> rows;
    for (const EpisodeMetrics& e : episodes) rows.insert(rows.end(), e.values.begin(), e.values.end());
    return summarize_rows(rows, bootstrap);
}

MetricsSummary paired_difference(std::span<const EpisodeMetrics> steered, std::span<const EpisodeMetrics> base,
                                 const Bootstrap& bootstrap) {
    if (steered.size() != base.size()) fail("steer: paired difference of ", steered.size(), " episodes and ", base.size());
    std::vector<double> rows;
    for (size_t i = 0; i < steered.size(); ++i)
        for (int m = 0; m < kMetricCount; ++m) rows.push_back(steered[i].values[m] - base[i].values[m]);
    return summarize_rows(rows, bootstrap);
}

std::string format_mean_std(const Estimate& v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f ± %.*f", digits, v.mean, digits, v.std);
    return buf;
}

std::string format_interval(const Estimate& v, int digits, bool sign) {
    char buf[96];
    if (sign) std::snprintf(buf, sizeof buf, "%+.*f [%+.*f, %+.*f]", digits, v.mean, digits, v.ci.lo, digits, v.ci.hi);
    else std::snprintf(buf, sizeof buf, "%.*f [%.*f, %.*f]", digits, v.mean, digits, v.ci.lo, digits, v.ci.hi);
    return buf;
}

}  // namespace interp::steer
