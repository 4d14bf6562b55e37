// The workbench's step view without any ImGui: a policy acting in one suite, one episode of it
// run once without a hook and kept step by step, and what the view asks of a kept step — what the
// policy says there when chosen neurons are switched off or set to an α (the same observation, one
// step's forward passes), which neurons wrote a slot's word (direct logit attribution,
// interp/attribution.h), and the scene at that moment (one camera frame, the episode's physics
// replayed with its own actions). Each answer is asked for once, when the person changes the step
// or an intervention; nothing runs per frame.
//
// Both policies are probed alike. The embedded policy's slots are its phrase's (z: up hold down),
// each over its own words; OpenVLA's are its 7 action dimensions, each over every logit row, its
// frame the scene replayed to the step and rendered as the run rendered it (LIBERO's wait steps
// ask no model: their outcome is refused, their frame is not).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "interp/attribution.h"
#include "src/core/png.h"
#include "src/sim/suite.h"
#include "src/vla/policy-model.h"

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
    std::vector<std::string> phrases;            // per step, what it said ("up hold left fast open"; "" on a wait step)
    bool complete = true;                        // run to its end (success or the step limit), not stopped at a step
};

// What one step says under a chosen hook.
struct StepOutcome {
    sim::Action action;                              // the simulator's command
    std::vector<std::vector<double>> probabilities;  // per slot, of each of StepProbe::slot_words(slot)
    std::vector<int64_t> words;                      // per slot, the token chosen
    std::string said;                                // what the policy said, for a person (the trace's phrase)
    // The step's input rows, [positions, d_model]: its prompt, then each slot's chosen token but
    // the last's, as decoding fed them; slot s's logits are those of first_slot_position + s.
    std::vector<float> inputs;
    int64_t first_slot_position = 0;
};

class StepProbe {
public:
    // Opens the policy in `policy_dir` (the embedded policy, or an OpenVLA checkpoint run with
    // `openvla` and its engine on `threads`) for `suite`.
    // Throws Error, one line, for a folder that is neither, a suite it cannot act in, or a policy
    // whose language model is not the one the workbench curates (`fingerprint`, of `model_dir`).
    StepProbe(const std::string& policy_dir, sim::Suite suite, const std::string& model_dir,
              const std::string& fingerprint, const vla::OpenVlaOptions& openvla = {}, int threads = 1);
    ~StepProbe();

    const sim::Suite& suite() const;

    // The slots a step's outcome has, their names, and the tokens each one's probabilities are of.
    int slots() const;
    const std::string& slot_name(int slot) const;
    const std::vector<int64_t>& slot_words(int slot) const;
    // A token as the view shows it: the embedded policy's word ("up"); an OpenVLA action token's
    // bin and its normalised value ("bin 131 +0.031"), any other token's piece.
    std::string word_label(int64_t token) const;

    // Runs task `task` (an index into suite().tasks) from `seed`'s layout, without a hook, and
    // keeps it; it replaces the episode kept before. With `last` >= 0 it stops once the policy has
    // acted at control step `last` (unless the episode ends first): what a step opened from the
    // evidence needs, where each step is seconds of OpenVLA-7B. run() is start() then collect().
    const EpisodeTrace& run(int task, uint64_t seed, int last = -1);
    const EpisodeTrace* episode() const;  // null before run()

    // The same on a thread of its own, so that a window goes on drawing while an episode runs for
    // an hour. start() throws Error for a task the suite lacks or while busy() (started, not yet
    // collected). done(): the episode has ended, and collect() will not wait. collect() waits for
    // it and keeps it (returning it; the episode kept before stays in place until then), throws
    // its Error, or returns null when cancel() stopped it before one of its steps. Nothing else
    // of the probe may be asked from another thread meanwhile; episode() and every step's answer
    // are the previous episode's until collect().
    struct JobProgress {
        int steps = 0, planned = 0;  // control steps taken, of at most `planned`
        double seconds = 0;          // since start()
    };
    void start(int task, uint64_t seed, int last = -1);
    bool busy() const;
    bool done() const;
    JobProgress progress() const;
    void cancel();
    const EpisodeTrace* collect();
    // Whether the policy was asked at kept step `step` (OpenVLA's first kLiberoWaitSteps are not).
    bool asks_model(size_t step) const;
    // Whether each step renders a frame and runs the towers and the language model (OpenVLA):
    // seconds a step at 7B, where the embedded policy takes milliseconds.
    bool sees_frames() const;

    // What the policy says at kept step `step` with `interventions` in place (none: the episode's
    // own step, as it was). Throws Error for a step past the end or one that asks no model.
    StepOutcome outcome(size_t step, const std::vector<Intervention>& interventions) const;
    // Which neurons wrote slot `slot`'s chosen word at that step, under the same interventions.
    Attribution attribute(const StepOutcome& outcome, size_t slot, const std::vector<Intervention>& interventions,
                          const AttributionParams& params) const;
    // The front camera's view of the scene at that step, width x height.
    RgbImage frame(size_t step, int width, int height) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace interp::ui
