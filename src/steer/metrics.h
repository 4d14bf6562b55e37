// The metrics of CTRL-STEER for one steered episode and their aggregate over episodes: the one
// implementation behind `interp eval`'s summaries and the report's steering tables.
//
// Per episode, over its execution steps (the warm-up is not counted), from the tool-centre height
// h_t above the table (m) and the tool speed s_t (cm/s) of the state each action was chosen from:
//   height_mean  mean of h_t (m)
//   height_p95   95th percentile of h_t (m), numpy's linear interpolation (core/stats.h)
//   aat          area of the height above the threshold, sum of max(0, h_t - h_th) * dt (m·s);
//                h_th is the midpoint of the reachable height range (sim::kReachLow..kReachHigh)
//   speed_mean   mean of s_t (cm/s)
//   sat          mean of (s_t - 20) over the steps with s_t > 20 cm/s (cm/s); 0 when there are none
//   success      the task's goal held when the episode ended
// Aggregates give mean and sample std across episodes (each episode weighs the same), and the
// success rate.
#pragma once

#include <span>
#include <string>
#include <vector>

namespace interp::steer {

inline constexpr double kSatThresholdCmS = 20.0;

struct EpisodeMetrics {
    double height_mean = 0, height_p95 = 0, aat = 0, speed_mean = 0, sat = 0;
    bool success = false;
};

// `heights` (m) and `speeds` (cm/s) per execution step, `dt` seconds per step, `height_threshold` h_th (m).
EpisodeMetrics episode_metrics(std::span<const double> heights, std::span<const double> speeds, bool success, double dt,
                               double height_threshold);

struct MeanStd {
    double mean = 0, std = 0;
};

struct MetricsSummary {
    int episodes = 0;
    MeanStd height_mean, height_p95, aat, speed_mean, sat;
    double success_rate = 0;  // 0 ... 1
};

MetricsSummary summarize(std::span<const EpisodeMetrics> episodes);

// "mean ± std" with `digits` decimals, as the tables print it.
std::string format_mean_std(const MeanStd& v, int digits);

}  // namespace interp::steer
