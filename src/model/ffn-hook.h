// Making the engine's FFN hook (model/engine.h) for a list of neurons: the one place that turns
// "these neurons, this mode, this alpha" into an FfnHook, for `interp forward`, `interp sim` and
// the steering runner. A neuron set's ids come checked from neuron_set_ids (interp/neuron-hook.h).
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include "src/model/engine.h"
#include "src/model/neuron-id.h"

namespace interp::model {

// "replace", "add" or "scale" (the command-line names); nullopt for anything else.
std::optional<HookMode> hook_mode_from_name(std::string_view name);
const char* hook_mode_name(HookMode mode);  // "none", "replace", "add", "scale"

// A hook acting on `neurons` in `mode`, with the same `alpha` for each (change hook.alpha[i]
// between forward calls to steer them apart); `record` keeps their pre-intervention activations.
// The engine refuses, on use, neurons its model lacks.
FfnHook ffn_hook_make(const std::vector<NeuronId>& neurons, HookMode mode, float alpha, bool record = false);

}  // namespace interp::model
