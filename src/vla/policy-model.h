// What the simulator's episodes and the steering runner drive: a policy model, read-only and
// shared by every episode and thread (MuJoCo's mjModel), that starts one run per episode (mjData:
// its KV cache, hook and memory of the last step). Two kinds implement it: the embedded VLA
// (vla/policy.h), which reads the simulator's state as prefix vectors, and OpenVLA
// (vla/openvla.h), which reads a camera frame rendered from the episode's env.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "src/model/checkpoint.h"
#include "src/model/engine.h"
#include "src/sim/env.h"
#include "src/sim/suite.h"

namespace interp::vla {

class PolicyRun {
public:
    virtual ~PolicyRun() = default;
    // One control step in `env`, whose state `observation` describes.
    virtual sim::Action act(const sim::Observation& observation, sim::Env& env) = 0;
    // The action the same step gives without the hook, leaving the run as it was before the call
    // (act's next step is the same with or without it): what the steering runner measures the
    // hook's effect on the command against. Costs one more step's forward passes.
    virtual sim::Action act_unhooked(const sim::Observation& observation, sim::Env& env) = 0;
    // The FFN hook of every forward from now on (model::ffn_hook_make makes one; change alpha
    // freely between steps). Mode none: no hook.
    virtual model::FfnHook& hook() = 0;
    virtual const model::EngineState& state() const = 0;  // recorded activations, with hook().record
    // What the last step said, for a person to read: the embedded policy's phrase (its words), or
    // OpenVLA's 7 action values ("x +0.412"); empty when the step did not ask the model (LIBERO's
    // wait steps).
    virtual std::vector<std::string> said() const = 0;
    // With hook().record: the hook's neurons' pre-hook activations where the last step's prompt
    // ends (where the first word or action token is predicted); empty when it did not ask the model.
    virtual const std::vector<float>& prompt_activations() const = 0;
};

class PolicyModel {
public:
    virtual ~PolicyModel() = default;
    virtual const std::string& dir() const = 0;
    virtual const model::Checkpoint& checkpoint() const = 0;
    // Throws Error naming the model's folder when it cannot act in `suite`'s scenes. Call once
    // before the suite's episodes.
    virtual void check_suite(const sim::Suite& suite) const = 0;
    // One episode of `instruction`. The model must outlive the run.
    virtual std::unique_ptr<PolicyRun> start(const std::string& instruction) const = 0;
    // The command axis (0 x, 1 y, 2 z) a concept word moves the tool along and its sign there
    // ("right": y, -1), or nullopt for a word that names no direction of this policy.
    virtual std::optional<std::pair<int, double>> word_axis(const std::string& word) const = 0;
};

// How an OpenVLA checkpoint is run: the norm_stats entry episodes un-normalise with ("": the only
// one); LIBERO's evaluation crop after the resize (vla/openvla.h), as OpenVLA's evaluation does
// for models trained with image augmentation; and how the towers, projector and prompt multiply
// its BF16 weights (model/engine.h).
struct OpenVlaOptions {
    std::string unnorm_key;
    bool center_crop = false;
    model::Activations activations = model::Activations::f32;
};

// The policy in `dir`: OpenVLA when the checkpoint holds vision towers, its engine on `threads`
// (0: every core; an episode farm gives it dist::cores_per_unit), else a policy folder of the embedded
// VLA, which refuses every option of `openvla` that is not its default. Throws Error, one line,
// as the chosen kind's loader does.
std::unique_ptr<PolicyModel> policy_open(const std::string& dir, const OpenVlaOptions& openvla, int threads);

}  // namespace interp::vla
