// The workbench's mutable state, without any ImGui: the candidates being curated, a person's
// decisions on them, the selection, the sorted and filtered view of the list, and the session
// file that keeps all of it across restarts.
//
// Session file (JSON, schema "interp.ui_session/1"):
//   {"schema", "model": {"fingerprint"}, "candidates": PATH, "export": PATH,
//    "decisions": [{"layer", "index", "decision": "keep"|"reject", "reason", "time"}],   (candidate order;
//                 interp::decisions_from_json reads them, as it reads decisions files and a set's manual_decisions)
//    "unexported_changes": bool, "ui": {"selected": "L9:117", "sort", "descending", "filter", "layers": [a, b], "show"}}
// Every change of a decision rewrites it atomically (autosave). A session made for another model
// is refused. The exported neuron set is interp::filter_candidates over the candidates with these
// decisions: byte for byte what `interp filter --decisions` writes for the same decisions.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "interp/filter.h"

namespace interp::ui {

// A candidate's name in the list: "L9:117".
std::string row_name(const Neuron& n);

enum class SortKey : int { rank, layer, cosine, purity, decision };
enum class Show : int { all, undecided, kept, rejected };

struct ViewParams {
    SortKey sort = SortKey::rank;
    bool descending = false;   // rank ascending is the candidates file's order (best cosine first)
    int64_t layer_min = 0, layer_max = 1 << 30;  // inclusive
    std::string text;          // substring of the name, the matched token or a top token's piece
    Show show = Show::all;
};

class State {
public:
    // The candidates to curate (read with interp::candidates_read); `path` names them in the
    // session and the export. Decisions already taken on neurons that are among the new
    // candidates carry over; the candidates' own decision fields are ignored.
    void set_candidates(Candidates candidates, const std::string& path);
    // A fresh match replaces the candidates: neurons decided before that the new match lacks are
    // appended to it (with their old entries), so that no decision is lost. Returns the candidates adopted.
    const Candidates& adopt_match(Candidates fresh, const std::string& path);
    const Candidates& candidates() const { return candidates_; }
    const std::string& candidates_path() const { return candidates_path_; }
    const std::string& fingerprint() const { return candidates_.model.fingerprint; }

    // The candidates, each with the person's decision (Neuron::decision, reason).
    const std::vector<Neuron>& rows() const { return candidates_.neurons; }
    // The row of a neuron, or -1 when it is not a candidate.
    int64_t find(int64_t layer, int64_t index) const;
    // "L9:117" or "9:117" -> row, or -1.
    int64_t find_name(const std::string& name) const;

    // Decisions. Each change marks the export stale and autosaves the session (when it has a path).
    void decide(int64_t row, Verdict v, const std::string& reason);
    void set_reason(int64_t row, const std::string& reason);  // keeps the verdict; ignored when undecided
    int64_t count(Verdict v) const;
    std::vector<Decision> decisions() const;  // in candidate order, each with the time of its last change
    bool unexported_changes() const { return unexported_; }

    // The list as shown: row numbers sorted and filtered by the view parameters. Recomputed only
    // when they change (set_view), never per frame.
    const std::vector<int32_t>& view() const { return view_; }
    const ViewParams& view_params() const { return params_; }
    void set_view(const ViewParams& p);
    void refresh_view();  // after decisions change, when the view filters by decision

    // Selection: a row number or -1; moves go along the view.
    int64_t selected() const { return selected_; }
    void select(int64_t row);
    void move_selection(int64_t delta);  // clamped to the view
    void select_next_undecided();
    // Position of the selection in the view, or -1.
    int64_t selected_position() const;

    // Session file: load restores decisions and UI state; throws Error naming the file for a
    // malformed session, a session of another model, or a decision on a neuron that is not a candidate.
    void session_load(const std::string& path);
    void session_save() const;  // atomic; no-op without a session path
    void set_session_path(const std::string& path) { session_path_ = path; }
    const std::string& session_path() const { return session_path_; }
    nlohmann::ordered_json session_json() const;

    // Export: writes the neuron set atomically to `export_path()` and clears the stale mark.
    // Throws Error (nothing decided, ...). Returns the set.
    NeuronSet export_set();
    void set_export_path(const std::string& path) { export_path_ = path; }
    const std::string& export_path() const { return export_path_; }
    FilterParams filter_params;  // keep (10), automatic (decide the undecided by purity)

private:
    void install(Candidates candidates);
    void autosave();
    Candidates candidates_;
    std::string candidates_path_, session_path_, export_path_;
    std::vector<std::string> decided_at_;             // by row: ISO 8601 UTC of the last change, "" if never
    std::unordered_map<int64_t, int64_t> by_neuron_;  // (layer << 32 | index) -> row
    std::vector<int32_t> view_;
    ViewParams params_;
    int64_t selected_ = -1;
    bool unexported_ = false;
};

// A token piece for display: SentencePiece's word marker "▁" as "·", newline as "⏎", tab as "→",
// the byte tokens <0x0A> and <0x09> likewise, other control bytes as \xNN.
std::string piece_display(const std::string& piece);

}  // namespace interp::ui
