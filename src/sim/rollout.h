// Episodes: a policy acting in one task, from one seed's layout, until the goal holds or the
// suite's step limit is reached, and what an episode leaves behind: a per-step trace (the tool's
// height and speed, the action taken) and demonstrations as JSON lines. Above one episode, the
// evaluation of a suite: tasks x seeds, each episode with a fresh policy, summed up per task and
// per suite (success rate, episode length, the tool's height and speed over the executed steps).
// `interp sim` runs its episodes here; a learned policy or a steering runner plugs in as the
// policy maker (a hook set or a controller lives inside the policy it makes) and reads the
// traces. Camera frames: sim/frames.h.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/sim/env.h"
#include "src/sim/suite.h"

namespace interp::sim {

// A policy turns what it observes into the next action. The scripted expert plans from privileged
// state instead, so it reads the env it was given: [&](const Observation&) { return expert.act(env); }.
using Policy = std::function<Action(const Observation&)>;
// Sees, at every step, the observation the action was chosen from and the action.
using StepObserver = std::function<void(const Observation&, const Action&)>;

// One control step, as the policy saw it when choosing the action.
struct StepRecord {
    double ee_height = 0;   // m, tool centre point above the table top
    double speed_cm_s = 0;  // cm/s, tool speed over the previous control step
    Action action;
};

struct EpisodeResult {
    bool success = false;           // the task's goal held after the last step
    std::vector<StepRecord> trace;  // one per control step taken: the episode stops at success or max_steps
    int steps() const { return static_cast<int>(trace.size()); }
};

// Resets to `seed`'s layout (task_reset) and runs `policy` until the task succeeds or the suite's
// max_steps run out; `on_step` (optional) is called before each action is applied.
EpisodeResult run_episode(const Suite& suite, const Task& task, Env& env, uint64_t seed, const Policy& policy,
                          const StepObserver& on_step = {});

// The same episode up to control step `last`: the policy is asked at steps 0 to `last`, and the
// action it gives at `last` is not applied, so the env holds that step's state (what a frame of
// it shows). False when the episode ended before reaching it; `result` (optional) holds the
// steps taken either way.
bool run_episode_until(const Suite& suite, const Task& task, Env& env, uint64_t seed, const Policy& policy, int last,
                       EpisodeResult* result = nullptr);

// Summary of some episodes. The height and speed figures are over their executed steps: every
// StepRecord of every trace (the state each action was chosen from), pooled, so a long episode
// weighs more than a short one. Zero everywhere for no episodes.
struct RolloutStats {
    int episodes = 0, successes = 0;
    double success_rate = 0;  // successes / episodes
    double mean_steps = 0;    // control steps per episode
    double height_mean = 0;   // m, tool centre above the table top
    double height_p95 = 0;    // m, 95th percentile by linear interpolation between closest ranks
                              // (numpy.percentile's default): with the n heights sorted,
                              // x[j] + f*(x[j+1] - x[j]) where j + f = 0.95*(n - 1), j whole
    double height_max = 0;    // m
    double speed_mean = 0;    // cm/s, tool speed
};

RolloutStats rollout_stats(const std::vector<const EpisodeResult*>& episodes);

// One task of a suite evaluation: its episodes, in the order of the seeds given.
struct TaskEvaluation {
    int task = 0;  // index into suite.tasks
    std::vector<EpisodeResult> episodes;
    RolloutStats stats;
};

struct SuiteEvaluation {
    std::vector<TaskEvaluation> tasks;  // in the order of the task indices given
    RolloutStats stats;                 // every episode of every task
};

// An evaluation of the tasks' episodes (each task's in the order of its seeds) with each task's
// stats and the suite's: how evaluate_suite and `interp sim` aggregate.
SuiteEvaluation suite_evaluation(std::vector<TaskEvaluation> tasks);

// Makes the policy of one episode, a fresh one each time (the scripted expert plans per task and
// seed; a learned policy starts with an empty KV cache). Called before the env is reset.
using PolicyMaker = std::function<Policy(const Task& task, uint64_t seed)>;
// Sees every step of every episode, before the action is applied.
using EpisodeStepObserver = std::function<void(const Task& task, uint64_t seed, const Observation&, const Action&)>;
// Told when an episode has ended, while the env still holds its last state.
using EpisodeEndObserver = std::function<void(const Task& task, uint64_t seed, const EpisodeResult&)>;

// Runs one episode per (task, seed), tasks outermost, in `env` (a scene of `suite`), and sums
// them up. Throws std::out_of_range for a task index outside suite.tasks.
SuiteEvaluation evaluate_suite(const Suite& suite, Env& env, const std::vector<int>& tasks, const std::vector<uint64_t>& seeds,
                               const PolicyMaker& make_policy, const EpisodeStepObserver& on_step = {},
                               const EpisodeEndObserver& on_end = {});

// An observation as JSON: {"ee_pos", "ee_vel", "gripper_opening", "ee_height", "speed_cm_s",
// "objects": {name: {"pos", "quat"}}}, in the units of sim::Observation.
nlohmann::ordered_json observation_json(const Observation& observation);

// One demonstration, a line of `interp sim --record` (JSON, then a newline): {"suite", "task",
// "seed", "step", "instruction", "observation", "action": [dx, dy, dz, gripper]}.
std::string demonstration_line(const Suite& suite, const Task& task, uint64_t seed, const Observation& observation,
                               const Action& action);

}  // namespace interp::sim
