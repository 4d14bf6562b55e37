// The workbench's Step tab (LM-Debugger's interventions, on a policy): choose a task, a seed and a
// step of an episode the policy acts; see the scene, each slot's word probabilities (the embedded
// policy's phrase slots, OpenVLA's action dimensions) and the command, and the neurons that wrote
// the chosen slot's word (direct logit attribution); switch neurons off or set their activation
// to an α, one by one or the kept candidates together, and see the words and the command change
// beside the step as it was. The work is StepProbe's (ui/step-probe.h), asked once per change.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include "ui/state.h"
#include "ui/step-probe.h"

namespace interp::ui {

class WidgetMap;

// Uploads an image as a texture the frame can draw, into `reuse` when not 0 (Backend::texture_rgb).
using TextureUpload = std::function<uintptr_t(const RgbImage& image, uintptr_t reuse)>;

class StepView {
public:
    StepView(StepProbe& probe, const State& state, TextureUpload upload);

    // Draws the tab's content. `focus` is called with a neuron the person clicked (to show it).
    void draw(WidgetMap& widgets, const std::function<void(int64_t layer, int64_t index)>& focus);
    // Runs task `task`'s episode (by name) from `seed`, when the one kept is another or stops
    // before `step`, and goes to `step` (clamped to the episode): the evidence tab's "open". A
    // policy that sees frames (OpenVLA) is run only to `step`. Throws Error for a task the suite
    // lacks.
    void open(const std::string& task, uint64_t seed, int64_t step);
    // One line on what the last change did, for the status bar ("" when nothing new).
    std::string take_status();
    // An episode runs, or the policy is asked about a step, on a thread of its own: a script waits
    // for it, and the window sleeps a little each frame, leaving the cores to it.
    bool busy() const { return probe_.busy() || asking_.valid(); }

private:
    void run_episode(int last = -1);  // starts StepProbe's job, `last` as its run's
    void finish_run();                // keeps the job's episode and goes to step_
    void draw_running(WidgetMap& widgets);
    void go_to(int64_t step);
    // What a question about the step gives back: for a new step or slot (fresh) the step as run and
    // its attribution, and the step with the interventions (none: as run).
    struct Answer {
        bool fresh = false;
        StepOutcome as_run;
        Attribution attribution;
        int slot = 0;
        std::optional<StepOutcome> steered;
        std::string error;
    };
    void ask_step();  // asks the step as run, its attribution and the step with the interventions
    void steer();     // asks the step with the interventions
    // Asks on a thread of its own (the StepProbe is asked nothing else meanwhile: the tab shows only
    // that it waits); answer() keeps what came back and writes the status line.
    void ask(std::function<Answer()> question);
    void answer(Answer a);
    void set_alpha(const model::NeuronId& id, bool on, float alpha);
    const Intervention* intervention(const model::NeuronId& id) const;

    void draw_controls(WidgetMap& widgets);
    std::vector<size_t> shown_words(int slot) const;
    void draw_phrase();
    void draw_attribution(WidgetMap& widgets, const std::function<void(int64_t, int64_t)>& focus);
    void draw_interventions(WidgetMap& widgets);

    StepProbe& probe_;
    const State& state_;
    TextureUpload upload_;

    int task_ = 0, seed_ = 0, step_ = 0, slot_ = 0;
    float alpha_ = 10;  // what "set to" gives the selected or the kept neurons
    std::vector<Intervention> interventions_;
    StepOutcome as_run_, steered_;
    std::vector<std::vector<size_t>> shown_;  // per slot, the words drawn (shown_words), chosen once per outcome
    Attribution attribution_;  // of the slot's word as run
    bool have_step_ = false;
    uintptr_t texture_ = 0;
    int frame_w_ = 0, frame_h_ = 0;
    std::string status_;
    std::future<Answer> asking_;  // last: waited for before the rest goes
    std::chrono::steady_clock::time_point asked_at_;
};

}  // namespace interp::ui
