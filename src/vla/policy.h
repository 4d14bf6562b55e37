// The embedded VLA acting: a policy folder (policy/network-file.h wrote it; config.json's
// "interp_policy" holds the projector's shape, the observation layout and the action grammar)
// run through the engine, one control step at a time.
//
// A step (vla/prompt.h's layout): the observation is encoded (vla/observation.h) with the
// previous action, the projector (Linear - GELU - Linear, the same operations training uses)
// turns its vectors into the prefix rows after BOS, then the instruction's pieces and the
// separator; one forward over all of them gives the first slot's logits. Each slot's words are
// softmaxed over that slot's words only, the most probable word is fed as the next position
// (through the KV cache; the last slot's word is not fed), and the slots' probabilities become
// the continuous command (vla/grammar.h). Every step is a new sequence (position 0), and the FFN
// hook acts on every position of every forward, as the engine's hook does.
//
// VlaModel is read-only after load and shared by every episode and thread (MuJoCo's mjModel);
// VlaPolicy is one episode's run state (KV cache, hook, previous action: mjData).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "src/model/checkpoint.h"
#include "src/model/engine.h"
#include "src/sim/env.h"
#include "src/sim/suite.h"
#include "src/vla/grammar.h"
#include "src/vla/observation.h"
#include "src/vla/policy-model.h"
#include "src/vla/prompt.h"

namespace interp::vla {

class VlaModel : public PolicyModel {
public:
    // Opens a policy folder. Throws Error, one line naming the file and the problem, for a folder
    // the engine cannot run, a config.json without interp_policy's projector, observation or
    // grammar, projector tensors that are missing or of the wrong shape, or a tokenizer without a
    // single piece for each grammar word.
    explicit VlaModel(const std::string& dir);
    ~VlaModel() override;
    VlaModel(const VlaModel&) = delete;
    VlaModel& operator=(const VlaModel&) = delete;

    const std::string& dir() const override;
    const model::Checkpoint& checkpoint() const override;
    const model::Engine& engine() const;  // one thread: episodes run side by side instead
    const Grammar& grammar() const;
    const ObservationLayout& layout() const;
    const PhraseTokens& phrase() const;

    // Throws Error naming config.json when a scene of `suite` does not fit the observation layout
    // (an object the model was not trained on, or more objects than its prefix slots). Call once
    // before the suite's episodes.
    void check_suite(const sim::Suite& suite) const override;
    // A VlaPolicy of `instruction`.
    std::unique_ptr<PolicyRun> start(const std::string& instruction) const override;
    // The grammar's: a word of its x, y or z slot with a nonzero value, signed by that value.
    std::optional<std::pair<int, double>> word_axis(const std::string& word) const override;

    // The projector: layout().slots encoded vectors of layout().dim() values to as many rows of
    // d_model, written to `out`.
    void project(const float* observation, float* out) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// What one step says under a chosen hook (VlaPolicy::probe): the action, each slot's word
// probabilities and chosen word, and the step's input embeddings (VlaPolicy::last_inputs).
struct StepOutcome {
    sim::Action action;
    std::vector<std::vector<double>> probabilities;
    std::vector<int64_t> words;
    std::vector<float> inputs;
};

class VlaPolicy : public PolicyRun {
public:
    // One episode of `instruction` (the task's words, tokenized once). `model` must outlive it.
    VlaPolicy(const VlaModel& model, const std::string& instruction);

    // One control step: the action the model says for this observation (see the top of the file).
    sim::Action act(const sim::Observation& observation);
    sim::Action act(const sim::Observation& observation, sim::Env&) override { return act(observation); }
    sim::Action act_unhooked(const sim::Observation& observation, sim::Env& env) override;
    // The step `observation` gets when the action before it was `previous` and `hook` is in place
    // of the run's own, leaving the run as it was (its hook, recording and memory of the last
    // step): the workbench's step view asks it again and again of one stored step.
    StepOutcome probe(const sim::Observation& observation, const sim::Action& previous, const model::FfnHook& hook);

    // The FFN hook of every forward from now on (ffn_hook_make makes one; change alpha
    // freely between steps). Mode none: no hook.
    model::FfnHook& hook() override { return state_.hook; }
    const model::EngineState& state() const override { return state_; }  // recorded activations, with hook().record

    // The last step's: per slot, the probability of each of its words (the grammar's order), and
    // the piece id of the word chosen (fed to the next slot, except the last).
    const std::vector<std::vector<double>>& probabilities() const { return probabilities_; }
    const std::vector<int64_t>& words() const { return words_; }
    // The last step's input embeddings, [positions, d_model]: BOS, the prefix rows, the
    // instruction, the separator, then each slot's chosen word but the last's; slot s's logits
    // are those of position first_slot_position() + s.
    std::vector<float> last_inputs() const;
    int64_t first_slot_position() const;
    // With hook().record: the hook's neurons' pre-hook activations at the last step's prompt end
    // (the first slot's position, where the phrase's first word is predicted); state().recorded
    // holds them at the last word fed instead.
    const std::vector<float>& prompt_activations() const override { return prompt_recorded_; }
    std::vector<std::string> said() const override;  // the words of words()
    // The action of the last step, which the next observation is encoded with (the gripper open
    // and no motion before the first step).
    const sim::Action& previous() const { return previous_; }

private:
    const VlaModel& model_;
    model::EngineState state_;
    std::vector<float> rows_;         // BOS, the prefix rows (refilled each step), instruction, separator
    std::vector<float> observation_;  // the encoded observation, slots x dim
    sim::Action previous_;
    std::vector<std::vector<double>> probabilities_;
    std::vector<int64_t> words_;
    std::vector<float> prompt_recorded_;
};

}  // namespace interp::vla
