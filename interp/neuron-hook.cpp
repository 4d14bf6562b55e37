#include "interp/neuron-hook.h"

#include "src/core/error.h"

#include "interp/match.h"

namespace interp {

std::vector<model::NeuronId> neuron_set_ids(const NeuronSet& set, const std::string& path, const model::Checkpoint& ck) {
    if (set.neurons.empty()) fail(path, ": the set holds no neurons, so there is nothing to steer or record");
    neurons_check_fit(set.model, set.neurons, path, model_info(ck));
    std::vector<model::NeuronId> ids;
    ids.reserve(set.neurons.size());
    for (const Neuron& n : set.neurons) ids.push_back({n.layer, n.index});
    return ids;
}

}  // namespace interp
