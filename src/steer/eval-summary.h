// What an evaluation's episodes say, as `interp eval` prints it, its file records it and the
// report shows it: a summary per suite, method and set (the neuron set itself or one of its
// random controls), the paired difference of each against the unsteered run on the same (task,
// seed) episodes, and where the set's effect falls among its controls' effects.
//
// One function of the episodes' metrics, so that a file's summary, a summary the paper-table job
// recomputes over joined parts and the report's tables are the same numbers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/steer/metrics.h"

namespace interp::steer {

inline constexpr const char* kBaselineMethod = "unsteered";

// One episode as the summaries see it.
struct EpisodeRecord {
    std::string suite, method, task_name;
    int control = -1;  // -1: the neuron set itself; i >= 0: random control set i
    int64_t task = -1;
    uint64_t seed = 0;
    EpisodeMetrics metrics;
};

struct SummaryRow {
    std::string suite, method;
    int control = -1;
    int64_t task = -1;  // -1: every task of the suite
    std::string task_name;
    MetricsSummary metrics;
    // Against the suite's unsteered episodes of the same (task, seed): `pairs` of them (0 when
    // there is no unsteered run, or for the unsteered run itself).
    int pairs = 0;
    MetricsSummary paired;
};

// One row per (suite, method, control) over all tasks, in order of first appearance, each
// followed by its per-task rows when `per_task`. Episodes pair by (task, seed) only where the task
// is recorded (task >= 0).
std::vector<SummaryRow> summarize_episodes(const std::vector<EpisodeRecord>& episodes, bool per_task);

// The axis the row's hook moved the command along most: "+x" ... "-z" when that axis's interval
// excludes 0, "0" when it holds it. Where the hook's effect was not measured, the same of the
// tool's move against unsteered; "" when neither is known.
std::string steering_direction(const SummaryRow& row);

// Where a method's effect with the set falls among the same method's effects with the random
// control sets, for one metric. The effect is the paired difference against unsteered when the
// suite has an unsteered run, else the metric's mean.
struct NullComparison {
    std::string suite, method;
    Metric metric = Metric::success;
    bool paired = false;            // effects are paired differences
    double set_effect = 0;
    std::vector<double> null_effects;  // one per control set, in their order
    int rank = 0;                   // 1 + the controls with a larger effect: 1 is the largest of all
    double p_upper = 0, p_lower = 0;  // (1 + controls >= the set's) / (N + 1), and <=
};

// For every (suite, method) with both the set's row and control rows (rows over all tasks).
std::vector<NullComparison> compare_to_controls(const std::vector<SummaryRow>& rows);

}  // namespace interp::steer
