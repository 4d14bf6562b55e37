// Running an evaluation file's episodes again (interp reproduce): each sampled episode with the
// seed, task, set or control set, controller and policy the file records, compared with the
// file's record of it, metrics and per-step traces, value for value. The file's summaries are
// checked against its own episodes too: they are a function of them (steer/eval-summary.h), so a
// summary that does not follow from them was edited.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "src/steer/eval-read.h"

namespace interp::steer {

struct ReproduceParams {
    size_t episodes = 0;      // how many of the file's episodes to run again, spread evenly; 0: all
    std::string policy;       // another folder than the one recorded ("": the recorded one)
    int threads = 2;
    std::function<void()> on_episode;  // called as each episode ends
};

struct EpisodeCheck {
    size_t index = 0;  // in the file's episodes
    std::string suite, method, task_name;
    int control = -1;
    uint64_t seed = 0;
    std::string difference;  // "" when identical; else where the episode first differs (core/json-diff.h)
};

struct EvalReproduction {
    std::string policy_folder;
    // What differs in what the episodes are run with: the policy's fingerprint, a controller
    // file's bytes. Empty when everything is as recorded.
    std::vector<std::string> inputs_changed;
    std::string summary_difference;  // "" when the file's summaries follow from its episodes
    std::vector<EpisodeCheck> episodes;
    bool identical() const;
};

// Indices of `n` of `total` items spread evenly (the first and, for n > 1, the last included);
// all of them for n = 0 or n >= total.
std::vector<size_t> spread_sample(size_t total, size_t n);

// Runs `file`'s episodes with what `info` (eval_info(file)) records. Throws Error naming the file
// and the field when the run cannot be made (a neuron the policy lacks, a missing RL file).
EvalReproduction reproduce_eval(const EvalFile& file, const EvalInfo& info, const ReproduceParams& params);

}  // namespace interp::steer
