#include "ui/evidence-panel.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <imgui.h>

#include "src/core/error.h"
#include "ui/draw.h"

namespace interp::ui {

namespace {

const char* const kAxisNames[] = {"x", "y", "z"};

// r as a bar from the middle: right and green when positive, left and red when negative.
void correlation_row(const char* name, double r) {
    ImGui::TextUnformatted(name);
    ImGui::SameLine(110);
    const float w = std::max(60.0f, ImGui::GetContentRegionAvail().x - 60), h = ImGui::GetTextLineHeight() * 0.8f;
    const ImVec2 at = ImGui::GetCursorScreenPos();
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const float mid = at.x + w / 2, y0 = at.y + 0.15f * ImGui::GetTextLineHeight();
    const float end = std::isnan(r) ? mid : mid + static_cast<float>(std::clamp(r, -1.0, 1.0)) * w / 2;
    dl->AddRectFilled(ImVec2(at.x, y0), ImVec2(at.x + w, y0 + h), ImGui::GetColorU32(ImVec4(0.2f, 0.21f, 0.24f, 1)));
    dl->AddRectFilled(ImVec2(std::min(mid, end), y0), ImVec2(std::max(mid, end), y0 + h), ImGui::GetColorU32(r >= 0 ? kKeep : kReject));
    dl->AddLine(ImVec2(mid, y0 - 1), ImVec2(mid, y0 + h + 1), ImGui::GetColorU32(kMuted));
    ImGui::Dummy(ImVec2(w, ImGui::GetTextLineHeight()));
    ImGui::SameLine();
    if (std::isnan(r)) ImGui::TextDisabled("n/a");  // a constant series: no correlation to show
    else ImGui::Text("%+.2f", r);
}

// A series as ImGui plots it, with its range in the overlay.
void series_plot(const char* id, const std::vector<float>& v, const std::string& label, float height) {
    if (v.empty()) return;
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    char overlay[128];
    std::snprintf(overlay, sizeof overlay, "%s  [%.3g, %.3g]", label.c_str(), *lo, *hi);
    // ImGui 1.86's plots take no -1 width: the width is given.
    const ImVec2 size(ImGui::GetContentRegionAvail().x, height);
    ImGui::PlotLines(id, v.data(), static_cast<int>(v.size()), 0, overlay, *lo, *hi == *lo ? *lo + 1 : *hi, size);
}

}  // namespace

void EvidencePanel::draw(const model::NeuronId& id, WidgetMap& widgets,
                         const std::function<void(const std::string&, uint64_t, int64_t)>& show_step) {
    const steer::Evidence& e = evidence_;
    const int k = e.find(id);
    if (k < 0) {
        ImGui::TextDisabled("L%lld:%lld is not among the neurons of %s", static_cast<long long>(id.layer), static_cast<long long>(id.index),
                            e.path.c_str());
        return;
    }
    const steer::NeuronEvidence& n = e.neurons[k];
    if (id != shown_) {
        shown_ = id;
        episode_ = n.top_steps.empty() ? 0 : static_cast<int>(n.top_steps.front().episode);
    }
    ImGui::TextDisabled("%s: %s", e.text ? "text evidence" : cat("evidence on ", e.suite).c_str(), e.path.c_str());
    if (const std::optional<bool> moves = steer::moves_with_word(n)) {
        ImGui::TextColored(*moves ? kKeep : kReject, "'%s' is %s%s: r with the command along it %+.2f — %s", n.word.c_str(),
                           n.axis_sign > 0 ? "+" : "-", kAxisNames[n.axis], n.axis_correlation,
                           *moves ? "moves with its word" : cat("does not move with its word (r < ", steer::kMovesWithWord, ")").c_str());
    } else if (n.axis >= 0) {
        ImGui::TextDisabled("'%s' is %s%s: the command (or the activation) never varied along it, so the evidence cannot tell",
                            n.word.c_str(), n.axis_sign > 0 ? "+" : "-", kAxisNames[n.axis]);
    } else if (!n.word.empty()) {
        ImGui::TextDisabled("'%s' is not an x, y or z word of the policy: no axis to move with", n.word.c_str());
    }
    ImGui::Text("activation mean %.4g  std %.4g  min %.4g  max %.4g", n.mean, n.std, n.min, n.max);

    // Distribution and correlations on the left, the episode on the right; the top steps below both.
    const float avail = ImGui::GetContentRegionAvail().x, figures_h = e.text ? 110 : 215;
    ImGui::BeginChild("evidence-left", ImVec2(avail * 0.45f, figures_h), false);
    if (!n.counts.empty()) {
        std::vector<float> counts(n.counts.begin(), n.counts.end());
        char overlay[96];
        std::snprintf(overlay, sizeof overlay, "distribution [%.3g, %.3g]", n.edges.front(), n.edges.back());
        ImGui::PlotHistogram("##histogram", counts.data(), static_cast<int>(counts.size()), 0, overlay, 0, FLT_MAX,
                             ImVec2(ImGui::GetContentRegionAvail().x, 70));
        track_item(widgets, "Histogram");
    }
    if (!e.text) {
        ImGui::TextDisabled("Pearson's r with");
        for (size_t c = 0; c < steer::kEvidenceCorrelations.size(); ++c) correlation_row(steer::kEvidenceCorrelations[c], n.correlation[c]);
    }
    ImGui::EndChild();
    if (e.text) {
        ImGui::TextDisabled("top contexts (the token in «»)");
        for (const steer::TextContext& c : n.top_contexts) {
            ImGui::Text("%+.4g", c.activation);
            ImGui::SameLine();
            ImGui::TextWrapped("%s", c.context.c_str());
        }
        return;
    }
    ImGui::SameLine();
    ImGui::BeginChild("evidence-right", ImVec2(0, figures_h), false);
    if (!e.episodes.empty()) {
        episode_ = std::clamp(episode_, 0, static_cast<int>(e.episodes.size()) - 1);
        const steer::EvidenceEpisode& ep = e.episodes[episode_];
        ImGui::SetNextItemWidth(-1);
        if (ImGui::BeginCombo("##episode", cat(ep.task_name, " seed ", ep.seed, ep.success ? "" : " (fails)").c_str())) {
            for (int i = 0; i < static_cast<int>(e.episodes.size()); ++i)
                if (ImGui::Selectable(cat(e.episodes[i].task_name, " seed ", e.episodes[i].seed, "##", i).c_str(), i == episode_)) episode_ = i;
            ImGui::EndCombo();
        }
        track_item(widgets, "Episode");
        std::vector<float> activation, height, command;
        for (size_t t = 0; t < ep.activations.size(); ++t) {
            activation.push_back(static_cast<float>(ep.activations[t][k]));
            height.push_back(static_cast<float>(ep.height_m[t] * 1e3));
            if (n.axis >= 0) command.push_back(static_cast<float>(ep.command_m[t][n.axis] * 1e3));
        }
        // OpenVLA's series start after LIBERO's wait steps: say where, since the plot counts from 0.
        series_plot("##activation", activation, ep.first_step ? cat("activation per step, from step ", ep.first_step) : "activation per step", 60);
        track_item(widgets, "Activation plot");
        series_plot("##height", height, "tool height (mm)", 40);
        if (n.axis >= 0) series_plot("##command", command, cat("command along ", kAxisNames[n.axis], " (mm/step)"), 40);
    }
    ImGui::EndChild();
    ImGui::TextDisabled("top steps%s", show_step ? " (open: the step in the step view)" : "");
    if (ImGui::BeginTable("top-steps", 4, ImGuiTableFlags_SizingFixedFit | ImGuiTableFlags_RowBg)) {
        for (size_t s = 0; s < n.top_steps.size(); ++s) {
            const steer::EvidenceStep& st = n.top_steps[s];
            const steer::EvidenceEpisode& ep = e.episodes[st.episode];
            ImGui::TableNextRow();
            ImGui::TableSetColumnIndex(0);
            ImGui::Text("%+.4g", st.activation);  // significant digits: activations run from 1e-3 to 10s by model
            // The button before the phrase, which runs past the panel's edge for OpenVLA's 7 values.
            ImGui::TableSetColumnIndex(1);
            if (show_step) {
                ImGui::PushID(static_cast<int>(s));
                if (ImGui::SmallButton("open")) show_step(ep.task_name, ep.seed, static_cast<int64_t>(st.step));
                ImGui::PopID();
                track_item(widgets, cat("open top step ", s + 1));
            }
            ImGui::TableSetColumnIndex(2);
            ImGui::Text("%s seed %llu step %zu", ep.task_name.c_str(), static_cast<unsigned long long>(ep.seed), st.step);
            ImGui::TableSetColumnIndex(3);
            std::string phrase;
            for (const std::string& w : st.phrase) phrase += (phrase.empty() ? "" : " ") + w;
            text_mono(phrase);
        }
        ImGui::EndTable();
    }
}

}  // namespace interp::ui
