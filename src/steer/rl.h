// The RL steering controller (CTRL-STEER's PPO controller) and its training in the suites.
//
// State of step t: [a_t, a_t - a_{t-1}, alpha_{t-1}, t/T] (3k + 1 values for a set of k neurons;
// a_t the set's pre-intervention activations at the last forward, a_{-1} = a_0, alpha_{-1} = 0).
// Action: one value u per neuron, alpha = 10 (1 + clip(u, -1, 1)), so alpha spans [0, 20] as u
// spans CleanRL's [-1, 1] box (the unclipped u is what PPO stores). Reward of the step's action:
// the concept's value at the next step (r_steer: height in m, speed in cm/s) plus lambda on the
// step that completes the task (r_task = 1). Evaluation acts with the mean action.
//
// Training (train_rl): optionally a warm start that clones the PID controller (episodes steered by
// PID, the actor fitted to its alpha and the critic to the returns), then PPO iterations, each a
// batch of episodes run side by side with a frozen copy of the policy and normaliser (each with its
// own noise stream from the seed), gathered in episode order, folded into the normaliser and the
// reward scale, and one PPO update (steer/ppo.h). Episodes use the policy's training seeds (1000
// and up), never the evaluation seeds. Deterministic for a seed, whatever the thread count.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/core/progress.h"
#include "src/core/provenance.h"

#include "src/steer/controller.h"
#include "src/steer/ppo.h"
#include "src/steer/runner.h"

namespace interp::steer {

inline constexpr double kRlAlphaMax = 20.0;
inline constexpr uint64_t kFirstTrainingSeed = 1000;

double alpha_from_action(double u);  // 10 (1 + clip(u, -1, 1))
double action_from_alpha(double alpha);

// What an RL controller learned for: checked when a file is applied.
struct RlMeta {
    SteerConcept quantity = SteerConcept::height;
    std::vector<model::NeuronId> neurons;                // the set, in its order
    std::string policy_fingerprint, suite, task;  // task: a task's name, or "all"
    double lambda = 500;
    bool pid_init = true;
    uint64_t seed = 0;
    int iterations = 0;
    nlohmann::json json() const;
    static RlMeta from_json(const nlohmann::json& meta, const std::string& path);
};

// A trained controller as loaded from a file: read-only, shared by every episode and thread.
struct RlPolicy {
    std::shared_ptr<const PpoTrainer> trainer;
    RlMeta meta;
    std::string path;
};

// Reads an interp.rl/1 file. Throws Error naming the file when it is not one, or (given) when it
// was trained for another concept, neuron set or policy.
RlPolicy rl_load(const std::string& path);
// The same from the file's text, read already (on another rank); `path` names it in errors.
RlPolicy rl_parse(const std::string& text, const std::string& path);
void rl_check_fit(const RlPolicy& rl, SteerConcept quantity, const std::vector<model::NeuronId>& neurons,
                  const std::string& policy_fingerprint);

// The episodes' controllers of an evaluation: the mean action of `rl`.
ControllerMaker rl_controller_maker(const RlPolicy& rl);

struct RlTrainParams {
    double lambda = 500;  // the paper's lambda in {100, 200, 500, 1000}
    bool pid_init = true;
    int iterations = 20;
    int episodes_per_iteration = 16;
    int imitation_episodes = 16;
    int imitation_epochs = 100;
    double imitation_lr = 1e-3;
    uint64_t seed = 0;
    int threads = 1;
    PpoConfig ppo;
    PidParams pid;
};

// One iteration of the learning curve (iteration 0: the PID warm start's episodes, when made).
struct RlIteration {
    int iteration = 0;
    int episodes = 0;
    int64_t steps = 0;
    double return_mean = 0;   // undiscounted sum of the raw rewards per episode
    double success_rate = 0;
    double metric_mean = 0;   // the concept's mean over each episode's steps, averaged over episodes
    double alpha_mean = 0;
    PpoStats stats;           // zeros for iteration 0
    double imitation_mse = 0; // iteration 0 only
};

struct RlTraining {
    std::shared_ptr<PpoTrainer> trainer;
    std::vector<RlIteration> curve;
};

// Trains a controller for `quantity` on the set `neurons` over `tasks` of `suite` (one task:
// per-task; several: one task-agnostic controller, episodes cycling through the tasks).
RlTraining train_rl(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<int>& tasks, SteerConcept quantity,
                    const std::vector<model::NeuronId>& neurons, const RlTrainParams& params,
                    const std::function<void(const RlIteration&)>& on_iteration = {});

// The learning curve as JSON: {"schema": "interp.rl_curve/1", "meta", "iterations": [...]}.
nlohmann::ordered_json rl_curve_json(const std::vector<RlIteration>& curve, const RlMeta& meta);

// A learning curve as read back (interp.rl_curve/1), for the report.
struct RlCurve {
    std::string path;
    Provenance provenance;  // how the file was made (src/core/provenance.h)
    RlMeta meta;
    std::vector<RlIteration> iterations;  // iteration, episodes, return, success, metric and alpha means
};
// Throws Error naming the file and the field at fault.
RlCurve rl_curve_read(const std::string& path);

// Where the learning curve of the controller file `path` goes: rl.json -> rl.curve.json.
std::string rl_curve_path(const std::string& path);

// train_rl on meta's neurons, then the controller written to `path` with `meta` (its iterations, seed, lambda and
// warm start filled in from params) and the learning curve beside it, both atomically; returns the
// controller as rl_load reads it back.
RlPolicy train_rl_file(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<int>& tasks, RlMeta meta,
                       const RlTrainParams& params, const std::string& path, const std::function<void(const RlIteration&)>& on_iteration = {});

// One controller to train: over `tasks`, described by `meta`, written to `path`.
struct RlJob {
    std::vector<int> tasks;
    RlMeta meta;
    std::string path;
};

// train_rl_file for each job (on its meta's neurons), the jobs shared out over the ranks of an MPI job (src/dist): a job
// trains on one rank, its episodes over params.threads. Rank 0 writes each controller and its
// curve as it arrives; every rank returns every controller, in the order of the jobs. Every rank
// must call it. `progress` (optional; units: the jobs, steps: rl_job_episodes(params)) counts a
// job's episodes an iteration at a time where it trains, the rest as it arrives on rank 0.
std::vector<RlPolicy> train_rl_jobs(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<RlJob>& jobs,
                                    const RlTrainParams& params, UnitProgress* progress = nullptr);
// The episodes one controller trains on: the warm start's, then every PPO iteration's.
uint64_t rl_job_episodes(const RlTrainParams& params);

}  // namespace interp::steer
