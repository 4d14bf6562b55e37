// A neuron set's neurons as the list of ids every later stage takes (the FFN hook, the steering
// runner, eval and RL files): the one place that checks a set fits the checkpoint it is applied to.
#pragma once

#include <string>
#include <vector>

#include "interp/neuron-set.h"
#include "src/model/checkpoint.h"
#include "src/model/neuron-id.h"

namespace interp {

// `set`'s neurons (its `neurons`, in their order). Throws Error naming `path` (the set's file) when
// the set holds none, was made for another model or names a neuron `ck` does not have.
std::vector<model::NeuronId> neuron_set_ids(const NeuronSet& set, const std::string& path, const model::Checkpoint& ck);

}  // namespace interp
