// The workbench's step view without any ImGui: the embedded policy acting in one suite, one
// episode of it run once without a hook and kept step by step, and what the view asks of a kept
// step — what the policy says there when chosen neurons are switched off or set to an α (the
// same observation, one step's forward passes), which neurons wrote a slot's word (direct logit
// attribution, interp/attribution.h), and the scene at that moment (one camera frame, the
// episode's physics replayed with its own actions). Each answer is asked for once, when the person
// changes the step or an intervention; nothing runs per frame.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "interp/attribution.h"
#include "src/core/png.h"
#include "src/sim/suite.h"
#include "src/vla/policy.h"

namespace interp::ui {

// Replace neuron `id`'s activation by `alpha` at every position of the step (0: switched off).
struct Intervention {
    model::NeuronId id;
    float alpha = 0;
};

struct EpisodeTrace {
    int task = 0;
    uint64_t seed = 0;
    bool success = false;
    std::vector<sim::Observation> observations;  // per step, as the policy saw it
    std::vector<sim::Action> actions;            // per step, what it did
    std::vector<std::string> phrases;            // per step, the words it said ("up hold left fast open")
};

class StepProbe {
public:
    // Opens the embedded policy in `policy_dir` for `suite` (a shipped suite's name or a suite
    // file). Throws Error, one line, for a folder that is not the embedded policy (OpenVLA's step
    // view is not built), a suite it cannot act in, or a policy whose language model is not the one
    // the workbench curates (`fingerprint`, of `model_dir`).
    StepProbe(const std::string& policy_dir, const std::string& suite, const std::string& model_dir,
              const std::string& fingerprint);
    ~StepProbe();

    const sim::Suite& suite() const;
    const vla::VlaModel& model() const;

    // Runs task `task` (an index into suite().tasks) from `seed`'s layout, without a hook, and
    // keeps it; it replaces the episode kept before.
    const EpisodeTrace& run(int task, uint64_t seed);
    const EpisodeTrace* episode() const;  // null before run()

    // What the policy says at kept step `step` with `interventions` in place (none: the episode's
    // own step, as it was).
    vla::StepOutcome outcome(size_t step, const std::vector<Intervention>& interventions) const;
    // Which neurons wrote slot `slot`'s chosen word at that step, under the same interventions.
    Attribution attribute(const vla::StepOutcome& outcome, size_t slot, const std::vector<Intervention>& interventions,
                          const AttributionParams& params) const;
    // The front camera's view of the scene at that step, width x height.
    RgbImage frame(size_t step, int width, int height) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// "up hold left fast open": a step's chosen words.
std::string phrase_of(const vla::VlaModel& model, const std::vector<int64_t>& words);

}  // namespace interp::ui
