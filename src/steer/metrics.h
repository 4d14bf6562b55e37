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
// and, per axis a of x, y, z (mm per step; 0 where the episode did not record it):
//   move_a       the tool's mean displacement between consecutive execution steps
//   command_a    the mean commanded displacement (the action's Δ)
//   hook_a       the mean effect of the hook on the command, over the steps it acted: the command
//                with the hook minus the command the same state gives without it
// Summaries give, per metric, the mean across episodes (each episode weighs the same; success's
// mean is the success rate), the sample std and the 95% percentile-bootstrap interval of the mean
// (core/stats.h, one bootstrap for all metrics). A paired difference is the summary of the
// per-episode differences between two runs of the same (task, seed) episodes.
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include "src/core/stats.h"

namespace interp::steer {

inline constexpr double kSatThresholdCmS = 20.0;
// Every summary's bootstrap: fixed, so that a summary is the same bytes from run to run, and
// recorded in each eval file.
inline constexpr Bootstrap kSummaryBootstrap{0, 2000, 0.95};

// The metrics, in the order files and tables give them.
enum class Metric {
    success, height_mean, height_p95, aat, speed_mean, sat,
    move_x, move_y, move_z, command_x, command_y, command_z, hook_x, hook_y, hook_z,
    count
};
inline constexpr int kMetricCount = static_cast<int>(Metric::count);

struct MetricInfo {
    const char* key;   // as files name it: "success_rate", "height_mean", ..., "move_x_mm", "hook_z_mm"
    const char* unit;  // "", "m", "m·s", "cm/s", "mm/step"
    int digits;        // decimals the tables print
};
const MetricInfo& metric_info(Metric metric);
// The per-axis metric of `axis` (0 x, 1 y, 2 z) in the group of `first` (move_x, command_x, hook_x).
inline Metric axis_metric(Metric first, int axis) { return static_cast<Metric>(static_cast<int>(first) + axis); }

// One value per metric (success: 1 or 0).
struct EpisodeMetrics {
    std::array<double, kMetricCount> values{};
    double& operator[](Metric m) { return values[static_cast<int>(m)]; }
    double operator[](Metric m) const { return values[static_cast<int>(m)]; }
    bool success() const { return (*this)[Metric::success] != 0; }
};

// Per execution step: `heights` (m), `speeds` (cm/s); `dt` seconds per step, `height_threshold` h_th (m).
EpisodeMetrics episode_metrics(std::span<const double> heights, std::span<const double> speeds, bool success, double dt,
                               double height_threshold);

// The per-axis metrics from 3 values (x, y, z) per step: `positions` (m) and `commands` (m) per
// execution step, `hook_effects` (m) per step the hook acted (any may be empty).
void add_axis_metrics(EpisodeMetrics& metrics, std::span<const double> positions, std::span<const double> commands,
                      std::span<const double> hook_effects);

// One metric across episodes.
struct Estimate {
    double mean = 0, std = 0;
    Interval ci;  // of the mean
    Estimate scaled(double k) const { return {k * mean, k * std, {k * ci.lo, k * ci.hi}}; }  // success in %, say
};

struct MetricsSummary {
    int episodes = 0;
    std::array<Estimate, kMetricCount> values;
    Estimate& operator[](Metric m) { return values[static_cast<int>(m)]; }
    const Estimate& operator[](Metric m) const { return values[static_cast<int>(m)]; }
    double success_rate() const { return (*this)[Metric::success].mean; }
};

MetricsSummary summarize(std::span<const EpisodeMetrics> episodes, const Bootstrap& bootstrap = kSummaryBootstrap);

// The summary of steered[i] - base[i], episode by episode (the two of one (task, seed) at each i).
MetricsSummary paired_difference(std::span<const EpisodeMetrics> steered, std::span<const EpisodeMetrics> base,
                                 const Bootstrap& bootstrap = kSummaryBootstrap);

// "mean ± std" with `digits` decimals, as the tables print it.
std::string format_mean_std(const Estimate& v, int digits);
// "mean [lo, hi]" with `digits` decimals; with `sign`, a + before positive numbers (a difference).
std::string format_interval(const Estimate& v, int digits, bool sign = false);

}  // namespace interp::steer
