// The steering runner: the embedded policy acting in a suite while controllers steer neuron sets
// through the FFN hook (CTRL-STEER's closed loop), one episode at a time or a whole evaluation
// spread over threads.
//
// An episode: the task's seed layout (sim::task_reset), then kWarmupSteps steps with the policy
// acting unsteered, then execution until the task succeeds or the suite's step limit (warm-up
// included, so an unsteered evaluation is `interp sim --policy`'s, step for step). At every
// execution step t, for each channel: the concept's value c_t is read from the observation
// (c* is fixed at t = 0: 2·h0 for height, h0 the height then; 30 cm/s for speed), the controller
// turns (c_t, c*, the set's pre-intervention activations at the last forward, t) into alpha, the
// hook replaces the set's activations by alpha at every position of the step's forward passes,
// and the simulation steps with the action the policy said. Every channel's neurons are recorded
// at every forward (the warm-up's too, so step 0's controller sees real activations).
//
// Traces hold one value per execution step, of the state the action was chosen from. Time is
// measured per step in three parts: the policy's forward passes, the controllers, and the rest
// of the step (the simulation and the observation).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "src/core/progress.h"
#include "src/model/engine.h"
#include "src/model/neuron-id.h"
#include "src/sim/env.h"
#include "src/sim/suite.h"
#include "src/steer/controller.h"
#include "src/steer/metrics.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

inline constexpr int kWarmupSteps = 20;
inline constexpr double kSpeedTargetCmS = 30.0;
inline constexpr double kHeightTargetFactor = 2.0;  // c* = 2·h0
// AAT's h_th: the midpoint of the tool's reachable height range (m).
inline constexpr double kHeightThreshold = 0.5 * (sim::kReachLow + sim::kReachHigh);
inline constexpr double kStepSeconds = 1.0 / sim::kControlHz;

enum class SteerConcept { height, speed };
std::optional<SteerConcept> concept_from_name(std::string_view name);  // "height", "speed"
const char* concept_name(SteerConcept quantity);
// c_t: the tool's height above the table (m) or its speed (cm/s).
double concept_value(SteerConcept quantity, const sim::Observation& observation);
// c* from the value at the first execution step.
double concept_target(SteerConcept quantity, double first_value);

// Makes the controller of one episode: of a task (index into the suite's tasks) from a seed.
using ControllerMaker = std::function<std::unique_ptr<Controller>(int task, uint64_t seed)>;

// One concept steered through one neuron set by one kind of controller.
struct Channel {
    SteerConcept quantity = SteerConcept::height;
    std::vector<model::NeuronId> neurons;  // the set, in its order
    ControllerMaker make_controller;
};

// What an episode steers, and what it measures beside that.
struct SteerPlan {
    std::vector<Channel> channels;
    // At each step the hook acts, also ask the policy for the command the same state gives without
    // it (one more forward pass, no simulation) and record the difference: the hook's effect.
    bool measure_hook_effect = false;
};

struct ChannelTrace {
    double first_value = 0, target = 0;  // c_0 and c*
    std::vector<float> alpha;            // [steps x set size], 0 where the controller steered nothing
    std::vector<float> activations;      // [steps x set size], what the controller observed
    std::vector<uint8_t> steered;        // per step: whether the hook acted
};

struct StepTimes {
    double policy_s = 0, controller_s = 0, sim_s = 0;  // summed over the execution steps
};

struct SteeredEpisode {
    int task = 0;
    uint64_t seed = 0;
    bool success = false;
    int steps = 0;                    // every control step, the warm-up included
    std::vector<double> height_m;     // per execution step
    std::vector<double> speed_cm_s;   // per execution step
    std::vector<double> position_m;   // the tool centre (x, y, z) per execution step
    std::vector<double> command_m;    // the commanded (dx, dy, dz) per execution step
    std::vector<double> hook_effect_m;  // (dx, dy, dz) with the hook minus without, per step it acted (when measured)
    std::vector<ChannelTrace> channels;
    StepTimes times;
    int execution_steps() const { return static_cast<int>(height_m.size()); }
};

// One episode of `task` from `seed` in `env` (a scene of `suite`), with one controller per
// channel (controllers[i] steers plan.channels[i]; reset here). `on_step` (optional) is called
// after each control step's action is chosen.
SteeredEpisode run_steered_episode(const vla::PolicyModel& model, const sim::Suite& suite, int task, uint64_t seed,
                                   sim::Env& env, const SteerPlan& plan, const std::vector<Controller*>& controllers,
                                   const std::function<void()>& on_step = {});

// The episodes (task, seed) spread over `threads`, each in an Env and with controllers of its own,
// returned in the order given: the same for any thread count. `on_episode` (optional) is called
// with each episode's index in keys as it ends, from the thread that ran it. Once every thread has
// stopped, the error of the earliest failing episode in keys' order is rethrown: the one a single
// thread would have met (core/threads.h).
using EpisodeKey = std::pair<int, uint64_t>;
using EpisodeDone = std::function<void(size_t index, const SteeredEpisode& episode)>;
std::vector<SteeredEpisode> run_episodes(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<EpisodeKey>& keys,
                                         const SteerPlan& plan, int threads, const EpisodeDone& on_episode = {});

// run_episodes over the ranks of an MPI job (src/dist): each rank runs its share of the keys over
// `threads`; rank 0 gathers every episode and returns them in the order given, the same bytes as
// one process would; other ranks return nothing. Every rank must call it.
//
// `progress` (optional; steps: suite.max_steps) counts key j's episode as its unit first_unit + j:
// its control steps where it runs, the rest as it arrives on rank 0.
std::vector<SteeredEpisode> run_episodes_on_ranks(const vla::PolicyModel& model, const sim::Suite& suite,
                                                  const std::vector<EpisodeKey>& keys, const SteerPlan& plan, int threads,
                                                  UnitProgress* progress = nullptr, uint64_t first_unit = 0);

// Every (task, seed) episode, tasks outermost (run_episodes_on_ranks: all of them on rank 0).
std::vector<SteeredEpisode> evaluate_steering(const vla::PolicyModel& model, const sim::Suite& suite,
                                              const std::vector<int>& tasks, const std::vector<uint64_t>& seeds,
                                              const SteerPlan& plan, int threads, UnitProgress* progress = nullptr,
                                              uint64_t first_unit = 0);

// The metrics of an episode (steer/metrics.h) over its execution steps.
EpisodeMetrics episode_metrics(const SteeredEpisode& episode);

}  // namespace interp::steer
