// Evaluation results as a file (schema interp.eval/1, which reports/steering.h reads): what was
// run (policy, neuron sets, controllers, seeds), a summary per suite, method and task, and every
// episode with its metrics and per-step traces.
//
//   {"schema": "interp.eval/1", "concept": "height", "concepts": ["height"],
//    "dt_s": 0.05, "height_threshold_m": 0.2275, "sat_threshold_cm_s": 20, "warmup_steps": 20,
//    "policy": {"folder", "fingerprint"}, "sets": [{"concept", "path", "neurons": [[layer, index], ...]}],
//    "seeds": {"first", "last", "count"},
//    "summary": [{"suite", "method", "episodes", "success_rate", "height_mean", "height_mean_std",
//                 "height_p95", "height_p95_std", "aat", "aat_std", "speed_mean", "speed_mean_std",
//                 "sat", "sat_std", "tasks": [{"task", "name", ...the same fields}]}],
//    "episodes": [{"suite", "task", "task_name", "seed", "method", "success", "steps",
//                  "metrics": {...}, "channels": [{"concept", "first_value", "target"}],
//                  "trace": {"height_m": [...], "speed_cm_s": [...], "alpha": [...],
//                            "alpha_neurons": [[...] per step], "activations": [[...] per step]}}]}
//
// "concept" is the first channel's (the report's tables steer by it); trace "alpha" is the mean
// alpha over that channel's neurons per step, "alpha_neurons" and "activations" are per neuron of
// every channel, channel after channel. Wall-clock time makes a file differ from run to run, so it
// is written ("timing") only when asked for.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/sim/suite.h"
#include "src/steer/runner.h"

namespace interp::steer {

// One method's episodes on one suite.
struct MethodRun {
    std::string method;  // as the tables print it: "unsteered", "C=5", "CTRL-STEER(PID)", ...
    const sim::Suite* suite = nullptr;
    std::vector<SteeredEpisode> episodes;
};

struct SetInfo {
    SteerConcept quantity = SteerConcept::height;
    std::string path;
    std::vector<model::NeuronId> neurons;
};

struct EvalInfo {
    std::string policy_folder, policy_fingerprint;
    std::vector<SetInfo> sets;  // one per channel, in the channels' order
    std::vector<uint64_t> seeds;
    bool timings = false;
};

// Per step, the time of each part averaged over every execution step of `episodes` (ms).
struct TimeSplit {
    double policy_ms = 0, controller_ms = 0, sim_ms = 0;
    int64_t steps = 0;
};
TimeSplit time_split(const std::vector<SteeredEpisode>& episodes);

nlohmann::ordered_json eval_json(const EvalInfo& info, const std::vector<MethodRun>& runs);

// Writes an eval file atomically, on one line: its per-step traces pretty-printed take 2.4 times
// the room (a suite's paper-table file was 60-145 MB so).
void eval_write(const std::string& path, const nlohmann::ordered_json& eval);

// The summary of one method's episodes (those of `task` only, or all with task -1).
MetricsSummary summarize_run(const MethodRun& run, int task = -1);

}  // namespace interp::steer
