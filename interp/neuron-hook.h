// A neuron set as the engine's FFN hook: the one place that checks a set fits the checkpoint it
// is applied to and turns its neurons into an FfnHook (model/ffn-hook.h), for `interp forward`
// and the rollouts that steer a set.
#pragma once

#include <string>

#include "interp/neuron-set.h"
#include "model/checkpoint.h"
#include "model/ffn-hook.h"

namespace interp {

// A hook acting on `set`'s neurons (its `neurons`, in their order) in `mode` with `alpha` for
// each; `record` keeps their pre-intervention activations. Throws Error naming `path` (the set's
// file) when the set was made for another model or names a neuron `ck` does not have.
FfnHook ffn_hook_from_set(const NeuronSet& set, const std::string& path, const Checkpoint& ck, HookMode mode, float alpha,
                          bool record = false);

}  // namespace interp
