// All of the workbench's ImGui drawing, shared by the window and the headless backends: model
// summary, concept editor, candidate list, the neuron window (its top tokens, and with the files
// for them its evidence, ui/evidence-panel.h, and the step view, ui/step-view.h), token search,
// session and export, the status bar, keyboard shortcuts and the quit dialog. Heavy work (matching, searches, sorting)
// runs only on a person's request or a change of selection, and its answer is kept.
//
// Keys (when no text field has the keyboard):
//   Up/Down, PageUp/PageDown, Home/End  move in the list     K keep     D drop (then type a reason)
//   U undecide     R edit the reason     N next undecided     / filter     Ctrl+F token search
//   Ctrl+E export  Ctrl+S save session   Ctrl+Q quit (asks once when the export is stale)
//   Enter in the reason field stores the reason; Escape leaves a field.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ui/script.h"
#include "ui/state.h"
#include "ui/workspace.h"

namespace interp::ui {

// Loads DejaVu Sans and DejaVu Sans Mono (fonts-dejavu-core) with the glyphs token pieces need
// (Latin, Greek, Cyrillic, arrows, ⏎, ·, ▁, ✓ ✗); falls back to ImGui's font with a warning.
// Call after ImGui::CreateContext and before the backend builds the font texture.
void fonts_load(float pixels = 16);
// The workbench's colours and spacing.
void style_apply();

class EvidencePanel;
class StepView;

class Panels {
public:
    // `workspace` may be null (no model: the list and the decisions only, as the benchmark uses it).
    Panels(State& state, const Workspace* workspace);
    // The neuron window's Evidence tab (interp evidence's file) and Step view tab (a policy acting);
    // either may be null. Both must outlive the panels. The evidence's top steps open in the step
    // view when `opens_evidence_steps` (the two are of one suite).
    void set_evidence(EvidencePanel* evidence) { evidence_ = evidence; }
    void set_step_view(StepView* step_view, bool opens_evidence_steps) {
        step_view_ = step_view;
        opens_evidence_steps_ = opens_evidence_steps;
    }

    // One frame of every panel; between ImGui::NewFrame and ImGui::Render.
    void draw();
    // The candidate list alone, filling the display (the benchmark's frame).
    void draw_candidate_list_only();

    WidgetMap& widgets() { return widgets_; }
    // A quit was asked for (Ctrl+Q, the window's close button): quits at once when the export is
    // up to date, otherwise asks once; a second request quits.
    void request_quit();
    bool quitting() const { return quit_; }
    // Selects a candidate by name ("L9:117") and scrolls to it; false when it is not one.
    bool select_name(const std::string& name);
    const std::string& status() const { return status_; }

private:
    struct Focus {
        int64_t layer = -1, index = -1;
        int64_t row = -1;  // candidate row, or -1 for a neuron that is not a candidate
    };
    void shortcuts();
    void panel_model();
    void panel_concept();
    void panel_candidates();
    void candidate_table(float height);
    void tracked_headers(int columns);
    void scroll_list_to_selection(float row_h, float height);
    void candidate_row(int32_t row, float row_h);
    void panel_detail();
    void neuron_tab();
    void show_step(const std::string& task, uint64_t seed, int64_t step);
    void decision_buttons();
    void reason_field(const Neuron& r);
    void panel_search();
    void panel_export();
    void status_bar();
    void quit_dialog();
    void sync_focus();
    void focus_neuron(int64_t layer, int64_t index);
    void hit_list(const char* prefix, const std::vector<NeuronHit>& hits);
    void apply_decision(Verdict v);
    void run_match();
    void run_token_search();
    void do_export();
    void save_session();
    void set_status(std::string message, bool error = false);
    // Records the last item's rectangle under `label` for scripted clicks.
    void track(const std::string& label);

    State& state_;
    const Workspace* ws_;
    EvidencePanel* evidence_ = nullptr;
    StepView* step_view_ = nullptr;
    bool opens_evidence_steps_ = false;
    enum class Tab { tokens, evidence, step };
    Tab tab_ = Tab::tokens;       // the neuron window's tab shown in the last frame
    int select_tab_ = -1;         // a Tab to bring to the front in the next frame, or -1
    WidgetMap widgets_;

    Focus focus_;
    int64_t synced_selection_ = -2;
    std::vector<PieceProb> focus_tokens_;   // for a neuron that is not a candidate
    std::vector<NeuronHit> neighbours_;     // of the focused neuron, computed on focus change
    std::vector<Workspace::PieceLogit> bottom_;  // the tokens it pushes down most, likewise
    std::string reason_buffer_;
    bool focus_reason_ = false, focus_filter_ = false, focus_search_ = false, scroll_to_selection_ = false;

    std::string concept_name_, concept_tokens_;
    int match_k_ = 5;
    std::string search_text_;
    std::vector<NeuronHit> search_hits_;
    std::string search_note_;

    std::string filter_text_;
    int layer_range_[2] = {0, 0};
    int show_ = 0;

    std::string status_;
    bool status_error_ = false;
    bool quit_ = false, quit_asked_ = false, open_quit_dialog_ = false;
};

}  // namespace interp::ui
