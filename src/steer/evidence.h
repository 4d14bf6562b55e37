// Activation evidence (interp evidence): when each listed neuron is active while a policy (the
// embedded one or OpenVLA) acts, and what moves with it. Every episode of the suite's tasks and
// seeds is run unsteered; at every control step that asks the model, each neuron's activation is
// read where the prompt ends (where the phrase's first word or the first action token is
// predicted: PolicyRun::prompt_activations), beside the step's instruction, what the policy said
// (PolicyRun::said: its phrase, or OpenVLA's 7 action values), its command per axis and the
// tool's height and speed. Per neuron: its distribution, its top-activating steps, and its
// Pearson correlation with each axis command, height and speed over every step. A word's axis
// is the policy's (PolicyModel::word_axis).
//
// The file (interp.evidence/1, one line):
//   {"schema", "provenance", "policy": {"folder", "fingerprint"}, "source" (the set or candidates),
//    (an OpenVLA policy's "policy" also has "openvla": {"unnorm_key", "center_crop", "activations"}),
//    "suite", ("suite_file": the suite file's absolute path, when it was one of the person's own),
//    "seeds": {"first", "last", "count"}, "position": "prompt end ...",
//    "neurons": [{"layer", "index", "word" (the concept word it was matched to, if known),
//                 "mean", "std", "min", "max", "histogram": {"edges", "counts"},
//                 "correlation": {"command_x", "command_y", "command_z", "height", "speed"}
//                 (each null where the series or the activation was constant: r is undefined),
//                 "axis", "axis_sign", "axis_correlation" (a word that names a direction of the
//                 policy; null likewise),
//                 "top_steps": [{"episode", "step" (the control step), "activation", "phrase", "task"}]}],
//    "episodes": [{"task", "task_name", "instruction", "seed", "success",
//                  "first_step" (the control step of each series' first entry: 0, or OpenVLA's
//                  10 after LIBERO's wait steps),
//                  "phrase": [[word, ...] per step], "command_m": [[dx, dy, dz] per step],
//                  "height_m": [...], "speed_cm_s": [...], "activations": [[per neuron] per step]}]}
//
// Episodes are shared over threads and ranks as eval's are (dist::gather_units): the same bytes,
// provenance aside, for any --threads and any number of ranks. steer/evidence-read.h reads it.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/model/neuron-id.h"
#include "src/sim/suite.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

// A command per axis (m per step) as the file records it: rounded to 0.1 µm, so that the text is
// short and the same on every machine that computes the same floats.
double evidence_command(double m_per_step);

struct EvidenceParams {
    std::vector<model::NeuronId> neurons;
    std::vector<std::string> words;  // per neuron, the concept word it was matched to ("" if unknown)
    std::string source;              // the set or candidates file
    std::string suite_file;          // the suite's file when it is not a shipped suite (recorded absolute)
    std::vector<int> tasks;
    std::vector<uint64_t> seeds;
    int threads = 2;
    int top_steps = 10;
    int bins = 20;
    // An OpenVLA policy's options, recorded so that its episodes can be run again as they were
    // (the report's frames); none for the embedded policy.
    std::optional<vla::OpenVlaOptions> openvla;
};

// The whole file on rank 0 (null on the other ranks, which share the episodes); `on_episode` is
// called on rank 0 as each arrives.
nlohmann::ordered_json evidence_json(const vla::PolicyModel& model, const sim::Suite& suite, const EvidenceParams& params,
                                     const std::function<void()>& on_episode = {});

}  // namespace interp::steer
