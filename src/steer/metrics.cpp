#include "src/steer/metrics.h"

#include <algorithm>
#include <cstdio>

#include "src/core/stats.h"

namespace interp::steer {

EpisodeMetrics episode_metrics(std::span<const double> heights, std::span<const double> speeds, bool success, double dt,
                               double height_threshold) {
    EpisodeMetrics m;
    m.success = success;
    m.height_mean = mean_of(heights);
    m.height_p95 = percentile_linear({heights.begin(), heights.end()}, 95);
    for (double h : heights) m.aat += std::max(0.0, h - height_threshold) * dt;
    m.speed_mean = mean_of(speeds);
    std::vector<double> above;
    for (double s : speeds)
        if (s > kSatThresholdCmS) above.push_back(s - kSatThresholdCmS);
    m.sat = mean_of(above);
    return m;
}

std::string format_mean_std(const MeanStd& v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f ± %.*f", digits, v.mean, digits, v.std);
    return buf;
}

MetricsSummary summarize(std::span<const EpisodeMetrics> episodes) {
    MetricsSummary s;
    s.episodes = static_cast<int>(episodes.size());
    auto field = [&](double EpisodeMetrics::*f) {
        std::vector<double> v;
        for (const EpisodeMetrics& e : episodes) v.push_back(e.*f);
        return MeanStd{mean_of(v), sample_std(v)};
    };
    s.height_mean = field(&EpisodeMetrics::height_mean);
    s.height_p95 = field(&EpisodeMetrics::height_p95);
    s.aat = field(&EpisodeMetrics::aat);
    s.speed_mean = field(&EpisodeMetrics::speed_mean);
    s.sat = field(&EpisodeMetrics::sat);
    int successes = 0;
    for (const EpisodeMetrics& e : episodes) successes += e.success;
    if (!episodes.empty()) s.success_rate = static_cast<double>(successes) / s.episodes;
    return s;
}

}  // namespace interp::steer
