#include "interp/neuron-hook.h"

#include <algorithm>

#include "interp/match.h"
#include "src/core/error.h"

namespace interp {

std::vector<model::NeuronId> neuron_set_ids(const NeuronSet& set, const std::string& path, const model::Checkpoint& ck) {
    if (set.neurons.empty()) fail(path, ": the set holds no neurons, so there is nothing to steer or record");
    neurons_check_fit(set.model, set.neurons, path, model_info(ck));
    std::vector<model::NeuronId> ids;
    ids.reserve(set.neurons.size());
    for (const Neuron& n : set.neurons) {
        const model::NeuronId id{n.layer, n.index};
        // Listed twice, a neuron would be steered (or summed into a control vector) twice.
        if (std::find(ids.begin(), ids.end(), id) != ids.end()) fail(path, ": neuron ", neuron_name(n.layer, n.index), " is listed twice");
        ids.push_back(id);
    }
    return ids;
}

}  // namespace interp
