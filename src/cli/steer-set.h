// What `interp eval` and `interp train-rl` both read from the command line: a neuron set checked
// against the policy it steers, and a suite's task selection.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sim/suite.h"
#include "vla/policy.h"

namespace interp::cli {

struct SteerSet {
    std::string path;
    std::vector<int64_t> layers, neurons;               // in the set's order
    std::vector<std::pair<int64_t, int64_t>> pairs() const;  // (layer, index)
};

// Reads a neuron set (interp.neuron_set/1). Throws Error naming `path` when it was made for
// another model or names a neuron the policy lacks.
SteerSet steer_set_read(const std::string& path, const vla::VlaModel& model);

// One task by name or index, or every task of the suite when `task` is empty.
std::vector<int> selected_tasks(const std::string& task, const sim::Suite& suite);

}  // namespace interp::cli
