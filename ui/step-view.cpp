#include "ui/step-view.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <utility>

#include <imgui.h>

#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/vla/openvla.h"
#include "ui/draw.h"

namespace interp::ui {

namespace {

constexpr int kFrameWidth = 320, kFrameHeight = 240;
constexpr int64_t kAttributed = 8;  // neurons listed at each end
// A slot's words shown: all of a slot of up to kShownWords (the embedded policy's phrase), else the
// kLikeliest most probable (an OpenVLA dimension's 32064 rows), each label cut at kLabelChars (a
// random model's long pieces), so that they fit beside the frame.
constexpr size_t kShownWords = 3, kLikeliest = 2, kLabelChars = 14;

std::string neuron_name(const model::NeuronId& id) { return cat("L", id.layer, ":", id.index); }

// `s` cut to `chars` characters (UTF-8), the last one an ellipsis when it was longer.
std::string shortened(const std::string& s, size_t chars) {
    size_t count = 0, cut = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        if ((static_cast<unsigned char>(s[i]) & 0xC0) == 0x80) continue;  // a continuation byte
        if (count == chars - 1) cut = i;
        if (++count > chars) return s.substr(0, cut) + "\xe2\x80\xa6";
    }
    return s;
}

std::string command_text(const sim::Action& a) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "x %+5.1f  y %+5.1f  z %+5.1f mm   gripper %+.2f", a.dx * 1e3, a.dy * 1e3, a.dz * 1e3, a.gripper);
    return buf;
}

}  // namespace

StepView::StepView(StepProbe& probe, const State& state, TextureUpload upload)
    : probe_(probe), state_(state), upload_(std::move(upload)) {}

std::string StepView::take_status() { return std::exchange(status_, {}); }

const Intervention* StepView::intervention(const model::NeuronId& id) const {
    for (const Intervention& i : interventions_)
        if (i.id == id) return &i;
    return nullptr;
}

void StepView::open(const std::string& task_name, uint64_t seed, int64_t step) {
    const int task = probe_.suite().task_index(task_name);
    if (busy()) {
        status_ = "the step view is busy (an episode runs or the policy is asked): wait for it, or Stop the episode";
        return;
    }
    const EpisodeTrace* e = probe_.episode();
    task_ = task, seed_ = static_cast<int>(seed);
    step_ = static_cast<int>(step);
    if (!e || e->task != task || e->seed != seed || (!e->complete && step >= static_cast<int64_t>(e->actions.size())))
        run_episode(probe_.sees_frames() ? static_cast<int>(step) : -1);  // which goes to step_
    else go_to(step);
}

void StepView::run_episode(int last) {
    try {
        probe_.start(task_, static_cast<uint64_t>(seed_), last);  // finish_run() goes to step_ once it has ended
    } catch (const Error& err) {
        status_ = err.what();
    }
}

void StepView::finish_run() {
    try {
        const EpisodeTrace* e = probe_.collect();
        if (!e) {
            status_ = cat(probe_.suite().tasks[task_].name, " seed ", seed_, ": stopped; the episode kept before stays");
            return;
        }
        status_ = cat(probe_.suite().tasks[task_].name, " seed ", seed_, ": ", e->actions.size(), " steps, ",
                      !e->complete ? "run to the step opened (Run episode runs it to its end)" : e->success ? "succeeds" : "does not succeed");
        have_step_ = false;
        go_to(std::min<int64_t>(step_, static_cast<int64_t>(e->actions.size()) - 1));
    } catch (const Error& err) {
        status_ = err.what();
    }
}

void StepView::draw_running(WidgetMap& widgets) {
    const StepProbe::JobProgress p = probe_.progress();
    ImGui::AlignTextToFramePadding();
    ImGui::Text("Running %s seed %d", probe_.suite().tasks[task_].name.c_str(), seed_);
    ImGui::SameLine();
    const float fraction = p.planned > 0 ? static_cast<float>(p.steps) / static_cast<float>(p.planned) : 0.0f;
    // At most `planned` steps: an episode that succeeds ends sooner, so the time left is an upper bound.
    const std::string left = p.steps > 0 ? cat(", at most ", format_duration(p.seconds / p.steps * (p.planned - p.steps)), " left") : "";
    ImGui::ProgressBar(fraction, ImVec2(-90, 0), cat(p.steps, " of ", p.planned, " steps", left).c_str());
    ImGui::SameLine();
    if (ImGui::Button("Stop")) probe_.cancel();
    track_item(widgets, "Stop episode");
    ImGui::TextDisabled("the policy acts on a thread of its own; its steps open when it is done");
}

void StepView::go_to(int64_t step) {
    const EpisodeTrace* e = probe_.episode();
    if (!e) return;
    step_ = static_cast<int>(std::clamp<int64_t>(step, 0, static_cast<int64_t>(e->actions.size()) - 1));
    try {
        const RgbImage frame = probe_.frame(step_, kFrameWidth, kFrameHeight);
        texture_ = upload_(frame, texture_);
        frame_w_ = frame.width, frame_h_ = frame.height;
    } catch (const Error& err) {
        status_ = err.what();
    }
    ask_step();
}

void StepView::ask_step() {
    if (!probe_.episode()) return;
    if (!probe_.asks_model(step_)) {
        have_step_ = false;
        status_ = cat("step ", step_, ": a LIBERO wait step (no motion, the gripper open); the model is asked from step ",
                      vla::kLiberoWaitSteps, " on");
        return;
    }
    ask([this, step = step_, slot = slot_, interventions = interventions_] {
        Answer a;
        a.fresh = true;
        a.as_run = probe_.outcome(step, {});
        AttributionParams params;
        params.top = kAttributed, params.ablate = 0;
        a.slot = std::clamp(slot, 0, static_cast<int>(a.as_run.words.size()) - 1);
        a.attribution = probe_.attribute(a.as_run, a.slot, {}, params);
        if (!interventions.empty()) a.steered = probe_.outcome(step, interventions);
        return a;
    });
}

void StepView::steer() {
    ask([this, step = step_, interventions = interventions_] {
        Answer a;
        if (!interventions.empty()) a.steered = probe_.outcome(step, interventions);
        return a;
    });
}

void StepView::ask(std::function<Answer()> question) {
    if (asking_.valid()) answer(asking_.get());  // one question at a time: two in one frame are asked in turn
    asked_at_ = std::chrono::steady_clock::now();
    asking_ = std::async(std::launch::async, [question = std::move(question)] {
        try {
            return question();
        } catch (const Error& err) {
            Answer a;
            a.error = err.what();
            return a;
        }
    });
}

void StepView::answer(Answer a) {
    if (!a.error.empty()) {
        have_step_ = false;
        status_ = a.error;
        return;
    }
    if (a.fresh) {
        as_run_ = std::move(a.as_run);
        attribution_ = std::move(a.attribution);
        slot_ = a.slot;
    }
    steered_ = a.steered ? std::move(*a.steered) : as_run_;
    shown_.clear();
    for (int s = 0; s < probe_.slots() && s < static_cast<int>(as_run_.probabilities.size()); ++s) shown_.push_back(shown_words(s));
    have_step_ = true;
    status_ = cat("step ", step_, ": ", as_run_.said);
    if (!interventions_.empty()) {
        // The attributed slot's word as run, and its probability and the command with the neurons set.
        const std::vector<int64_t>& words = probe_.slot_words(slot_);
        const size_t w = std::find(words.begin(), words.end(), as_run_.words[slot_]) - words.begin();
        char change[200];
        std::snprintf(change, sizeof change, "%s: p(%s) %.3f -> %.3f; command z %+.1f -> %+.1f mm", probe_.slot_name(slot_).c_str(),
                      probe_.word_label(as_run_.words[slot_]).c_str(), as_run_.probabilities[slot_][w], steered_.probabilities[slot_][w],
                      as_run_.action.dz * 1e3, steered_.action.dz * 1e3);
        status_ += cat("  ->  with ", interventions_.size(), " neuron", interventions_.size() == 1 ? "" : "s", " set: ", steered_.said,
                       " (", change, ")");
    }
}

void StepView::set_alpha(const model::NeuronId& id, bool on, float alpha) {
    auto it = std::find_if(interventions_.begin(), interventions_.end(), [&](const Intervention& i) { return i.id == id; });
    if (!on) {
        if (it != interventions_.end()) interventions_.erase(it);
    } else if (it != interventions_.end()) {
        it->alpha = alpha;
    } else {
        interventions_.push_back({id, alpha});
    }
}

void StepView::draw(WidgetMap& widgets, const std::function<void(int64_t, int64_t)>& focus) {
    if (probe_.busy()) {
        if (!probe_.done()) return draw_running(widgets);
        finish_run();
    }
    if (asking_.valid()) {
        if (asking_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
            const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked_at_).count();
            ImGui::TextDisabled("asking the policy at step %d: %.0f s (OpenVLA-7B: one action's forward passes, 15-40 s here)", step_, seconds);
            return;
        }
        answer(asking_.get());
    }
    draw_controls(widgets);
    const EpisodeTrace* e = probe_.episode();
    if (!e) {
        ImGui::TextDisabled("choose a task and a seed, then Run episode: the policy acts it once, and every step can be opened");
        return;
    }
    ImGui::Separator();
    // The scene on the left, what the policy said on the right; below, who wrote it and what is set.
    const float frame_w = std::min<float>(kFrameWidth, ImGui::GetContentRegionAvail().x * 0.34f);
    ImGui::BeginGroup();
    if (texture_) {
        ImGui::Image(reinterpret_cast<ImTextureID>(texture_), ImVec2(frame_w, frame_w * frame_h_ / std::max(1, frame_w_)));
        track_item(widgets, "Frame");
    }
    const sim::Observation& o = e->observations[step_];
    ImGui::TextDisabled("tool height %.1f mm   speed %.1f cm/s", o.ee_height * 1e3, o.speed_cm_s);
    ImGui::EndGroup();
    ImGui::SameLine();
    ImGui::BeginGroup();
    if (have_step_) draw_phrase();
    else if (!probe_.asks_model(step_))
        ImGui::TextDisabled("a LIBERO wait step: no motion, the gripper open; the model is asked from step %d on", vla::kLiberoWaitSteps);
    ImGui::EndGroup();
    if (!have_step_) return;
    ImGui::Separator();
    const float below = ImGui::GetContentRegionAvail().x;
    ImGui::BeginChild("attribution", ImVec2(below * 0.62f, 0), false);
    draw_attribution(widgets, focus);
    ImGui::EndChild();
    ImGui::SameLine();
    ImGui::BeginChild("interventions", ImVec2(0, 0), false);
    draw_interventions(widgets);
    ImGui::EndChild();
}

void StepView::draw_controls(WidgetMap& widgets) {
    const sim::Suite& suite = probe_.suite();
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Task");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(170);
    if (ImGui::BeginCombo("##task", suite.tasks[task_].name.c_str())) {
        for (int t = 0; t < static_cast<int>(suite.tasks.size()); ++t) {
            if (ImGui::Selectable(suite.tasks[t].name.c_str(), t == task_)) task_ = t;
            track_item(widgets, "task " + suite.tasks[t].name);
        }
        ImGui::EndCombo();
    }
    track_item(widgets, "Task");
    ImGui::SameLine();
    ImGui::TextUnformatted("Seed");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(90);
    ImGui::InputInt("##seed", &seed_, 1, 10, ImGuiInputTextFlags_AutoSelectAll);
    seed_ = std::max(0, seed_);
    track_item(widgets, "Seed");
    ImGui::SameLine();
    if (ImGui::Button("Run episode")) run_episode();
    track_item(widgets, "Run episode");
    const EpisodeTrace* e = probe_.episode();
    if (!e) return;
    ImGui::SameLine();
    ImGui::TextDisabled("%s seed %llu: %zu steps, %s", suite.tasks[e->task].name.c_str(), static_cast<unsigned long long>(e->seed),
                        e->actions.size(), !e->complete ? "run to the step opened" : e->success ? "succeeds" : "fails");

    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Step");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(90);
    int step = step_;
    if (ImGui::InputInt("##step", &step, 0, 0, ImGuiInputTextFlags_AutoSelectAll | ImGuiInputTextFlags_EnterReturnsTrue)) go_to(step);
    track_item(widgets, "Step");
    ImGui::SameLine();
    if (ImGui::ArrowButton("##previous", ImGuiDir_Left)) go_to(step_ - 1);
    track_item(widgets, "Previous step");
    ImGui::SameLine();
    if (ImGui::ArrowButton("##next", ImGuiDir_Right)) go_to(step_ + 1);
    track_item(widgets, "Next step");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(-1);
    int slide = step_;
    if (ImGui::SliderInt("##step-slider", &slide, 0, static_cast<int>(e->actions.size()) - 1) && slide != step_) go_to(slide);
    track_item(widgets, "Step slider");
    ImGui::TextDisabled("\"%s\"", suite.tasks[e->task].instruction.c_str());
}

namespace {

const ImVec4 kSteered(0.98f, 0.62f, 0.25f, 1);

// A probability as a bar `width` wide; with `steered` >= 0 the lower half shows that one instead.
void probability_bar(double p, double steered, const ImVec4& colour, float width) {
    const float h = ImGui::GetTextLineHeight() * 0.75f;
    const ImVec2 at = ImGui::GetCursorScreenPos();
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const float y0 = at.y + 0.15f * ImGui::GetTextLineHeight();
    dl->AddRectFilled(ImVec2(at.x, y0), ImVec2(at.x + width, y0 + h), ImGui::GetColorU32(ImVec4(0.2f, 0.21f, 0.24f, 1)));
    const float half = steered >= 0 ? h / 2 : h;
    dl->AddRectFilled(ImVec2(at.x, y0), ImVec2(at.x + width * static_cast<float>(p), y0 + half), ImGui::GetColorU32(colour));
    if (steered >= 0)
        dl->AddRectFilled(ImVec2(at.x, y0 + half), ImVec2(at.x + width * static_cast<float>(steered), y0 + h), ImGui::GetColorU32(kSteered));
    ImGui::Dummy(ImVec2(width, ImGui::GetTextLineHeight()));
}

}  // namespace

// The words of `slot` the view shows, as indices into its words: every one of a small slot (the
// embedded policy's phrase), in its order; of a large one (an OpenVLA dimension, over every logit
// row) the kLikeliest as run, most probable first, the last of them giving way to the one chosen
// with the neurons set when that is another.
std::vector<size_t> StepView::shown_words(int slot) const {
    const std::vector<double>& p = as_run_.probabilities[slot];
    std::vector<size_t> shown(p.size());
    std::iota(shown.begin(), shown.end(), size_t{0});
    if (p.size() <= kShownWords) return shown;
    std::partial_sort(shown.begin(), shown.begin() + kLikeliest, shown.end(), [&](size_t a, size_t b) { return p[a] > p[b]; });
    shown.resize(kLikeliest);
    if (!interventions_.empty()) {
        const std::vector<int64_t>& words = probe_.slot_words(slot);
        const size_t steered = std::find(words.begin(), words.end(), steered_.words[slot]) - words.begin();
        if (std::find(shown.begin(), shown.end(), steered) == shown.end()) shown.back() = steered;
    }
    return shown;
}

void StepView::draw_phrase() {
    const bool steered = !interventions_.empty();
    ImGui::TextDisabled("each slot's words as run%s", steered ? "; orange: with the neurons set" : "");
    const std::vector<std::vector<size_t>>& shown = shown_;
    size_t columns = 0;
    float label_w = 0;  // the widest label shown, so that each p lines up after it
    for (size_t s = 0; s < shown.size(); ++s) {
        columns = std::max(columns, shown[s].size());
        for (size_t w : shown[s])
            label_w = std::max(label_w, text_mono_width(shortened(probe_.word_label(probe_.slot_words(static_cast<int>(s))[w]), kLabelChars)));
    }
    const float p_at = std::max(80.0f, label_w + 12);
    if (ImGui::BeginTable("phrase", static_cast<int>(columns) + 1, ImGuiTableFlags_SizingFixedFit)) {
        for (size_t s = 0; s < shown.size(); ++s) {
            const std::vector<int64_t>& words = probe_.slot_words(static_cast<int>(s));
            ImGui::TableNextRow();
            ImGui::TableSetColumnIndex(0);
            ImGui::TextColored(static_cast<int>(s) == slot_ ? kAccent : kMuted, "%s", probe_.slot_name(static_cast<int>(s)).c_str());
            for (size_t c = 0; c < shown[s].size(); ++c) {
                const size_t w = shown[s][c];
                ImGui::TableSetColumnIndex(static_cast<int>(c) + 1);
                const int64_t id = words[w];
                const bool chosen = id == as_run_.words[s], chosen_steered = steered && id == steered_.words[s];
                const ImVec4& colour = chosen_steered && !chosen ? kSteered : chosen ? kAccent : kMuted;
                // word and p as run; below, the bar (its lower half with the neurons set) and that p.
                ImGui::BeginGroup();
                text_mono(shortened(probe_.word_label(id), kLabelChars), &colour);
                ImGui::SameLine(p_at);
                const double p = as_run_.probabilities[s][w];
                ImGui::Text("%.2f", p);
                probability_bar(p, steered ? steered_.probabilities[s][w] : -1, chosen ? kAccent : kMuted, p_at - 8);
                if (steered) {
                    ImGui::SameLine(p_at);
                    ImGui::TextColored(kSteered, "%.2f", steered_.probabilities[s][w]);
                }
                ImGui::EndGroup();
            }
        }
        ImGui::EndTable();
    }
    ImGui::TextDisabled("command as run");
    text_mono(command_text(as_run_.action));
    if (steered) {
        ImGui::TextColored(kSteered, "with the neurons set");
        text_mono(command_text(steered_.action), &kSteered);
    }
}

void StepView::draw_attribution(WidgetMap& widgets, const std::function<void(int64_t, int64_t)>& focus) {
    ImGui::AlignTextToFramePadding();
    ImGui::TextDisabled("which neurons wrote the word of slot");
    for (int s = 0; s < probe_.slots(); ++s) {
        if (s > 0) ImGui::SameLine();
        if (ImGui::RadioButton(probe_.slot_name(s).c_str(), slot_ == s) && slot_ != s) {
            slot_ = s;
            ask_step();
        }
        track_item(widgets, "slot " + probe_.slot_name(s));
    }
    ImGui::PushStyleColor(ImGuiCol_Text, ImGui::GetStyleColorVec4(ImGuiCol_TextDisabled));
    ImGui::TextWrapped("'%s': logit %.3f; the FFN neurons' direct contributions (activation x logit per unit, the final norm "
                       "held at its scale) sum to %+.3f",
                       probe_.word_label(attribution_.token).c_str(), attribution_.logit, attribution_.ffn_total);
    ImGui::PopStyleColor();
    const ImGuiTableFlags flags = ImGuiTableFlags_RowBg | ImGuiTableFlags_SizingFixedFit | ImGuiTableFlags_BordersInnerV;
    if (!ImGui::BeginTable("attribution", 5, flags)) return;
    ImGui::TableSetupColumn("neuron", ImGuiTableColumnFlags_WidthFixed, 90);
    ImGui::TableSetupColumn("activation", ImGuiTableColumnFlags_WidthFixed, 80);
    ImGui::TableSetupColumn("contribution", ImGuiTableColumnFlags_WidthFixed, 90);
    ImGui::TableSetupColumn("off", ImGuiTableColumnFlags_WidthFixed, 40);
    ImGui::TableSetupColumn("candidate", ImGuiTableColumnFlags_WidthStretch);
    ImGui::TableHeadersRow();
    bool changed = false;
    const auto row = [&](const NeuronContribution& c, const ImVec4& colour) {
        const std::string name = neuron_name(c.id);
        ImGui::TableNextRow();
        ImGui::TableSetColumnIndex(0);
        ImGui::PushID(name.c_str());
        if (ImGui::Selectable(name.c_str(), false)) focus(c.id.layer, c.id.index);
        track_item(widgets, "step " + name);
        ImGui::TableSetColumnIndex(1);
        ImGui::Text("%+.3f", c.activation);
        ImGui::TableSetColumnIndex(2);
        ImGui::TextColored(colour, "%+.3f", c.contribution);
        ImGui::TableSetColumnIndex(3);
        const Intervention* i = intervention(c.id);
        bool off = i && i->alpha == 0;
        if (ImGui::Checkbox("##off", &off)) {
            set_alpha(c.id, off, 0);
            changed = true;
        }
        track_item(widgets, "off " + name);
        ImGui::TableSetColumnIndex(4);
        const int64_t r = state_.find(c.id.layer, c.id.index);
        if (r >= 0) {
            const Neuron& n = state_.rows()[r];
            ImGui::TextColored(n.decision == Verdict::keep ? kKeep : n.decision == Verdict::reject ? kReject : kUndecided, "%s",
                               n.decision == Verdict::keep ? "kept" : n.decision == Verdict::reject ? "dropped" : "candidate");
        }
        ImGui::PopID();
    };
    for (const NeuronContribution& c : attribution_.promoters) row(c, kKeep);
    for (const NeuronContribution& c : attribution_.suppressors) row(c, kReject);
    ImGui::EndTable();
    if (changed) steer();
}

void StepView::draw_interventions(WidgetMap& widgets) {
    bool changed = false;
    ImGui::AlignTextToFramePadding();
    ImGui::TextDisabled("set to");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(70);
    ImGui::InputFloat("##alpha", &alpha_, 0, 0, "%.1f", ImGuiInputTextFlags_AutoSelectAll);
    track_item(widgets, "Alpha");
    const int64_t selected = state_.selected();
    if (selected >= 0) {
        const Neuron& r = state_.rows()[selected];
        if (ImGui::Button(cat("the selected ", row_name(r)).c_str())) {
            set_alpha({r.layer, r.index}, true, alpha_);
            changed = true;
        }
        track_item(widgets, "Set selected");
    }
    if (ImGui::Button("the kept candidates")) {
        int64_t n = 0;
        for (const Neuron& r : state_.rows())
            if (r.decision == Verdict::keep) set_alpha({r.layer, r.index}, true, alpha_), ++n;
        if (n == 0) status_ = "no candidate is kept yet (K keeps the selected one)";
        changed = n > 0;
    }
    track_item(widgets, "Set kept");
    if (ImGui::Button("Clear")) {
        changed = !interventions_.empty();
        interventions_.clear();
    }
    track_item(widgets, "Clear interventions");
    for (size_t k = 0; k < interventions_.size(); ++k) {
        Intervention& i = interventions_[k];
        const std::string name = neuron_name(i.id);
        ImGui::PushID(static_cast<int>(k));
        ImGui::TextUnformatted(name.c_str());
        ImGui::SameLine(90);
        ImGui::SetNextItemWidth(70);
        // α replaces the neuron's activation at every position of the step; 0 switches it off.
        if (ImGui::InputFloat("##neuron-alpha", &i.alpha, 0, 0, "%.2f", ImGuiInputTextFlags_AutoSelectAll | ImGuiInputTextFlags_EnterReturnsTrue))
            changed = true;
        track_item(widgets, "alpha " + name);
        ImGui::SameLine();
        const bool remove = ImGui::SmallButton("remove");
        track_item(widgets, "remove " + name);
        ImGui::PopID();
        if (remove) {
            interventions_.erase(interventions_.begin() + static_cast<std::ptrdiff_t>(k));
            changed = true;
            break;
        }
    }
    if (changed) steer();
}

}  // namespace interp::ui
