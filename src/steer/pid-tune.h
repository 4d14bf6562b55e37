// Tuning CTRL-STEER's PID for one neuron set, concept, policy and suite, on training seeds, and
// the file `interp eval --controller pid:FILE` steers with (schema interp.pid/1).
//
// The search is stated, not hidden: candidate gains are drawn at random (std::mt19937_64 from a
// recorded seed) on a log scale relative to the concept's error scale s (0.1 m of height, 10 cm/s
// of speed) and alpha's ceiling:
//   K_P = a_P * hi / s,  K_I = a_I * hi / (s * window),  K_D = a_D * hi / s,
//   a_P in [0.05, 20], a_I and a_D in [0.01, 5] log-uniform (each of a_I, a_D 0 with chance 1/4),
// the paper's gains being candidate 0. Every candidate steers the same episodes (every task of
// the suite, or one, on the seeds given; 1000 and up, the training seeds); the objective is
//   J = success rate - mean over episodes of min(1, mean_t |c_t - c*| / |c*|),
// success against the relative tracking error, each in [0, 1]. The highest J wins (the first of
// equals). Every candidate and its J are written into the file.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/model/neuron-id.h"
#include "src/sim/suite.h"
#include "src/steer/controller.h"
#include "src/steer/runner.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

struct PidCandidate {
    PidParams gains;
    double objective = 0, success = 0, tracking_error = 0;
};

struct PidTuneParams {
    int candidates = 24;  // the paper's gains and 23 drawn
    uint64_t seed = 0;
    int window = 20;
    double hi = 20.0;
    int threads = 1;
};

struct PidTuning {
    SteerConcept quantity = SteerConcept::height;
    std::vector<model::NeuronId> neurons;
    std::string policy_fingerprint, suite, task;  // task: a name or "all"
    std::vector<uint64_t> seeds;
    int episodes = 0;  // per candidate
    PidTuneParams params;
    std::vector<PidCandidate> candidates;  // in the order tried
    size_t best = 0;
};

// Every candidate on the episodes (task, seed) of `tasks` x `seeds`, shared over threads;
// `on_candidate` after each. `progress` (optional; units: the candidates, steps: their episodes)
// counts each episode as it ends.
PidTuning tune_pid(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<int>& tasks,
                   const std::vector<uint64_t>& seeds, SteerConcept quantity, const std::vector<model::NeuronId>& neurons,
                   const PidTuneParams& params, const std::function<void(const PidCandidate&)>& on_candidate = {},
                   UnitProgress* progress = nullptr);

// J and its parts for a run's episodes.
PidCandidate pid_objective(const std::vector<SteeredEpisode>& episodes, SteerConcept quantity);

nlohmann::ordered_json pid_tuning_json(const PidTuning& tuning);

// A tuned PID file: the best gains, and what they were tuned for.
struct PidFile {
    std::string path;
    PidParams gains;
    SteerConcept quantity = SteerConcept::height;
    std::vector<model::NeuronId> neurons;
    std::string policy_fingerprint, suite;
};
PidFile pid_read(const std::string& path);
// Throws Error naming the file when it was tuned for another concept, set, policy or suite.
void pid_check_fit(const PidFile& pid, SteerConcept quantity, const std::vector<model::NeuronId>& neurons,
                   const std::string& policy_fingerprint, const std::string& suite);

}  // namespace interp::steer
