// A neuron set as an FFN hook, after checking it fits the checkpoint.
#include "interp/neuron-hook.h"

#include "interp/match.h"

namespace interp {

FfnHook ffn_hook_from_set(const NeuronSet& set, const std::string& path, const Checkpoint& ck, HookMode mode, float alpha,
                          bool record) {
    neurons_check_fit(set.model, set.neurons, path, model_info(ck));
    std::vector<NeuronId> neurons;
    neurons.reserve(set.neurons.size());
    for (const Neuron& n : set.neurons) neurons.push_back({n.layer, n.index});
    return ffn_hook_make(neurons, mode, alpha, record);
}

}  // namespace interp
