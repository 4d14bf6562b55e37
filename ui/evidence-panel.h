// The workbench's Evidence tab: what `interp evidence` recorded for the selected neuron — its
// word and whether its activation moves with the word's axis (the second opinion beside
// purity), its distribution, its correlations with the command, height and speed, its activation
// over an episode beside the height and the command along its word's axis, and its top steps
// (each opens in the step view) or, for a text model's evidence, its top contexts.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "src/steer/evidence-read.h"

namespace interp::ui {

class WidgetMap;

class EvidencePanel {
public:
    explicit EvidencePanel(steer::Evidence evidence) : evidence_(std::move(evidence)) {}
    const steer::Evidence& evidence() const { return evidence_; }

    // Draws `id`'s evidence. `show_step(task, seed, step)`, when set, opens a top step in the step view.
    void draw(const model::NeuronId& id, WidgetMap& widgets,
              const std::function<void(const std::string& task, uint64_t seed, int64_t step)>& show_step);

private:
    steer::Evidence evidence_;
    model::NeuronId shown_{-1, -1};
    int episode_ = 0;  // the episode plotted: the top step's when the neuron changes
};

}  // namespace interp::ui
