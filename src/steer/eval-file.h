// Evaluation results as a file (schema interp.eval/1, which steer/eval-read.h reads): what was
// run (policy, neuron sets, random control sets, controllers, seeds), a summary per suite, method
// and set with intervals and paired differences (steer/eval-summary.h), the set against its
// controls, and every episode with its metrics and per-step traces.
//
//   {"schema": "interp.eval/1", "concept": "height", "concepts": ["height"],
//    "dt_s": 0.05, "height_threshold_m": 0.2275, "sat_threshold_cm_s": 20, "warmup_steps": 20,
//    "bootstrap": {"method": "percentile", "resamples", "level", "seed"},
//    "provenance": {...} (src/core/provenance.h),
//    "policy": {"folder", "fingerprint", "unnorm_key", "center_crop", "activations"}, "suite_file": PATH (when one was given),
//    "sets": [{"concept", "path", "neurons": [[layer, index], ...]}],
//    "methods": [{"method", "controllers": [CONTROLLER per set (steer/controller-spec.h)]}],
//    "controls": {"seed", "sets": [[[layer, index], ...], ...]},                       (with controls)
//    "seeds": {"first", "last", "count"}, "hook_effect": true,
//    "summary": [{"suite", "method", "control" (a control set's index), "episodes",
//                 METRIC, METRIC_std, METRIC_ci: [lo, hi], ... for every metric (steer/metrics.h),
//                 "vs_unsteered": {"pairs", METRIC, METRIC_ci, ...},
//                 "tasks": [{"task", "name", ...the same fields}]}],
//    "null": [{"suite", "method", "metric", "paired", "set_effect", "null_effects", "rank",
//              "p_upper", "p_lower"}],                                                    (with controls)
//    "episodes": [{"suite", "task", "task_name", "seed", "method", "control", "success", "steps",
//                  "metrics": {...}, "channels": [{"concept", "first_value", "target"}],
//                  "trace": {"height_m": [...], "speed_cm_s": [...], "position_m": [[x, y, z], ...],
//                            "command_m": [[dx, dy, dz], ...], "hook_effect_m": [[dx, dy, dz], ...],
//                            "alpha": [...], "alpha_neurons": [[...] per step],
//                            "activations": [[...] per step]}}]}
//
// "concept" is the first channel's (the report's tables steer by it); trace "alpha" is the mean
// alpha over that channel's neurons per step, "alpha_neurons" and "activations" are per neuron of
// every channel, channel after channel; "hook_effect_m" has a row per step the hook acted, when
// the run measured it. Wall-clock time makes a file differ from run to run, so it is written
// ("timing") only when asked for.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/sim/suite.h"
#include "src/steer/controller-spec.h"
#include "src/steer/eval-summary.h"
#include "src/steer/runner.h"
#include "src/vla/policy-model.h"  // OpenVlaOptions

namespace interp::steer {

// One method's episodes on one suite.
struct MethodRun {
    std::string method;  // as the tables print it: "unsteered", "C=5", "CTRL-STEER(PID)", ...
    const sim::Suite* suite = nullptr;
    std::vector<SteeredEpisode> episodes;
    int control = -1;  // -1: the neuron set; i: EvalInfo::controls[i] in its place
};

struct SetInfo {
    SteerConcept quantity = SteerConcept::height;
    std::string path;
    std::vector<model::NeuronId> neurons;
};

struct EvalInfo {
    std::string policy_folder, policy_fingerprint;
    vla::OpenVlaOptions openvla;  // how an OpenVLA policy ran: its norm_stats key as given, crop, activations
    std::string suite_file;    // the suite file evaluated, when not a named suite
    std::vector<SetInfo> sets;  // one per channel, in the channels' order
    std::vector<std::vector<model::NeuronId>> controls;  // random sets in the first set's place
    uint64_t controls_seed = 0;
    std::vector<MethodSpec> methods;  // what steered each method's episodes
    std::vector<uint64_t> seeds;
    bool hook_effect = false;  // the runs measured the hook's effect on the command
    bool timings = false;
};

// What an arm of the evaluation steers: the sets with one controller each (makers[i] for set i),
// the first set replaced by control set `control` when it is >= 0.
SteerPlan eval_plan(const EvalInfo& info, const std::vector<ControllerMaker>& makers, int control);

// Per step, the time of each part averaged over every execution step of `episodes` (ms).
struct TimeSplit {
    double policy_ms = 0, controller_ms = 0, sim_ms = 0;
    int64_t steps = 0;
};
TimeSplit time_split(const std::vector<SteeredEpisode>& episodes);

nlohmann::ordered_json eval_json(const EvalInfo& info, const std::vector<MethodRun>& runs);

// One episode as the file holds it (without "timing_s").
nlohmann::ordered_json eval_episode_json(const EvalInfo& info, const MethodRun& run, const SteeredEpisode& e);

// The episodes of runs as the summaries see them.
std::vector<EpisodeRecord> episode_records(const std::vector<MethodRun>& runs);
// The "summary" and (with controls) "null" fields of an eval file with these episodes, set in `eval`.
void eval_set_summary(nlohmann::ordered_json& eval, const std::vector<EpisodeRecord>& episodes);

// Writes an eval file atomically, on one line: its per-step traces pretty-printed take 2.4 times
// the room (a suite's paper-table file was 60-145 MB so).
void eval_write(const std::string& path, const nlohmann::ordered_json& eval);

}  // namespace interp::steer
