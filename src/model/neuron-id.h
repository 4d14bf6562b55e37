// Which FFN neuron: (layer, index), index counting the inputs of that layer's down_proj (0 ... d_ff-1).
// Its written name is "LAYER:NEURON", optionally after an L ("9:117", "L9:117"), as the workbench
// and the reports print it; this is the one parser of that name (command lines, ui scripts, plants).
#pragma once

#include <compare>
#include <cstdint>
#include <optional>
#include <string_view>

namespace interp::model {

struct NeuronId {
    int64_t layer = 0;
    int64_t index = 0;
    auto operator<=>(const NeuronId&) const = default;  // by layer, then index
};

// "9:117" or "L9:117" (or "l9:117"): two non-negative decimal integers, nothing around them;
// nullopt for anything else.
std::optional<NeuronId> neuron_id_parse(std::string_view text);

}  // namespace interp::model
