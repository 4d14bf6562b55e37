// What `interp eval`, `interp sim` and `interp train-rl` select before they steer: a neuron set
// checked against the policy it steers, as the list of ids the runner, the hook and the eval and
// RL files take, and a suite's tasks.
#pragma once

#include <string>
#include <vector>

#include "src/model/neuron-id.h"
#include "src/sim/suite.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

struct SteerSet {
    std::string path;
    std::vector<model::NeuronId> neurons;  // in the set's order
};

// Reads a neuron set (interp.neuron_set/1). Throws Error naming `path` when it was made for
// another model or names a neuron the policy lacks.
SteerSet steer_set_read(const std::string& path, const vla::PolicyModel& model);

// `count` random control sets for `set`: each has, in every layer, as many neurons as the set has
// there (so the same size and layer proportions), drawn uniformly from that layer's `d_ff`
// neurons, distinct, and none of them the set's; sorted by layer and index. One std::mt19937_64
// seeded with `seed` draws them in turn (an index as floor(u * d_ff / 2^64), as core/stats.h
// draws), so the first k sets of any count are the same. Throws Error when a layer has too few
// other neurons.
std::vector<std::vector<model::NeuronId>> draw_control_sets(const std::vector<model::NeuronId>& set, int64_t d_ff, int count,
                                                            uint64_t seed);

// One task by name or index, or every task of the suite when `task` is empty.
std::vector<int> selected_tasks(const std::string& task, const sim::Suite& suite);

}  // namespace interp::steer
