// Episodes: a policy acting in one task, from one seed's layout, until the goal holds or the
// suite's step limit is reached, and what an episode leaves behind: a per-step trace (the tool's
// height and speed, the action taken) and demonstrations as JSON lines. `interp sim` runs its
// episodes here; a learned policy or a steering runner plugs in as the Policy callback (a hook
// set or a controller lives inside it) and reads the trace. Camera frames: sim/frames.h.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/env.h"
#include "sim/suite.h"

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

// An observation as JSON: {"ee_pos", "ee_vel", "gripper_opening", "ee_height", "speed_cm_s",
// "objects": {name: {"pos", "quat"}}}, in the units of sim::Observation.
nlohmann::ordered_json observation_json(const Observation& observation);

// One demonstration, a line of `interp sim --record` (JSON, then a newline): {"suite", "task",
// "seed", "step", "instruction", "observation", "action": [dx, dy, dz, gripper]}.
std::string demonstration_line(const Suite& suite, const Task& task, uint64_t seed, const Observation& observation,
                               const Action& action);

}  // namespace interp::sim
