#include "src/model/ffn-hook.h"

namespace interp::model {

std::optional<HookMode> hook_mode_from_name(std::string_view name) {
    if (name == "replace") return HookMode::replace;
    if (name == "add") return HookMode::add;
    if (name == "scale") return HookMode::scale;
    return std::nullopt;
}

const char* hook_mode_name(HookMode mode) {
    switch (mode) {
        case HookMode::none: return "none";
        case HookMode::replace: return "replace";
        case HookMode::add: return "add";
        case HookMode::scale: return "scale";
    }
    return "?";
}

FfnHook ffn_hook_make(const std::vector<NeuronId>& neurons, HookMode mode, float alpha, bool record) {
    FfnHook hook;
    hook.mode = mode;
    hook.record = record;
    hook.neurons = neurons;
    hook.alpha.assign(neurons.size(), alpha);
    return hook;
}

}  // namespace interp::model
