// The workbench's mutable state, without any ImGui: the candidates being curated, a person's
// decisions on them, the selection, the sorted and filtered view of the list, and the session
// file that keeps all of it across restarts.
//
// Session file (JSON, schema "interp.ui_session/1"):
//   {"schema", "model": {"fingerprint"}, "candidates": PATH, "export": PATH,
//    "decisions": [{"layer", "index", "decision": "keep"|"reject", "reason", "time"}],   (candidate order)
//    "unexported_changes": bool, "ui": {"selected": "L9:117", "sort", "descending", "filter", "layers": [a, b], "show"}}
// Every change of a decision rewrites it atomically (autosave). A session made for another model
// is refused. The exported neuron set is interp::filter_candidates over the candidates JSON with
// these decisions: byte for byte what `interp filter --decisions` writes for the same decisions.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "interp/neuron-set.h"

namespace interp::ui {

enum class Verdict : int8_t { undecided, keep, reject };

struct TokenShown {
    int32_t id = 0;
    float prob = 0;
    bool on_concept = false;
};

// One candidate, as the list and the detail panel show it.
struct Row {
    int64_t layer = 0, index = 0, flat = 0;
    std::string name;           // "L9:117"
    std::string matched_token;  // the concept word it is nearest to
    float cosine = 0, purity = 0;
    bool suggest_keep = false;
    std::vector<std::pair<std::string, float>> cosines;  // per concept query
    int64_t tokens_begin = 0, tokens_count = 0;           // into State::tokens
    // The person's decision.
    Verdict verdict = Verdict::undecided;
    std::string reason;
    std::string time;  // ISO 8601 UTC of the last change
};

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
    // Candidates from an interp.candidates/1 JSON (checked); `path` names it in errors and the session.
    // Decisions already taken on neurons that are among the new candidates carry over.
    void set_candidates(const nlohmann::json& candidates, const std::string& path);
    // A fresh match replaces the candidates: neurons decided before that the new match lacks are
    // appended to it (with their old entries), so that no decision is lost. Returns the JSON adopted.
    const nlohmann::json& adopt_match(nlohmann::json fresh, const std::string& path);
    // Candidates built in memory (the benchmark's 7B-shaped list of every neuron): rows with their
    // tokens (Row::tokens_begin/count index `tokens`), the pieces by token id, the model's
    // fingerprint. There is no candidates JSON behind them, so there is nothing to export.
    void set_rows(std::vector<Row> rows, std::vector<TokenShown> tokens, std::vector<std::string> pieces,
                  const std::string& fingerprint);
    const nlohmann::json& candidates_json() const { return candidates_; }
    const std::string& candidates_path() const { return candidates_path_; }
    const std::string& fingerprint() const { return fingerprint_; }

    const std::vector<Row>& rows() const { return rows_; }
    const std::vector<TokenShown>& tokens() const { return tokens_; }
    // The piece of a token id as the candidates file spells it ("" when unknown).
    const std::string& piece(int32_t id) const;
    // The row of a neuron, or -1 when it is not a candidate.
    int64_t find(int64_t layer, int64_t index) const;
    // "L9:117" or "9:117" -> row, or -1.
    int64_t find_name(const std::string& name) const;

    // Decisions. Each change marks the export stale and autosaves the session (when it has a path).
    void decide(int64_t row, Verdict v, const std::string& reason);
    void set_reason(int64_t row, const std::string& reason);  // keeps the verdict; ignored when undecided
    int64_t count(Verdict v) const;
    std::vector<Decision> decisions() const;  // in candidate order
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
    nlohmann::ordered_json export_set();
    void set_export_path(const std::string& path) { export_path_ = path; }
    const std::string& export_path() const { return export_path_; }
    FilterParams filter_params;  // keep (10), automatic (decide the undecided by purity)

private:
    void install(std::vector<Row> rows, std::vector<TokenShown> tokens, std::vector<std::string> pieces);
    void autosave();
    nlohmann::json candidates_;
    std::string candidates_path_, fingerprint_, session_path_, export_path_;
    std::vector<Row> rows_;
    std::vector<TokenShown> tokens_;
    std::vector<std::string> pieces_;  // by token id, for ids seen in the candidates
    std::unordered_map<int64_t, int64_t> by_neuron_;  // (layer << 32 | index) -> row
    std::vector<int32_t> view_;
    ViewParams params_;
    int64_t selected_ = -1;
    bool unexported_ = false;
};

// A token piece for display: SentencePiece's word marker "▁" as "·", newline as "⏎", tab as "→",
// the byte tokens <0x0A> and <0x09> likewise, other control bytes as \xNN.
std::string piece_display(const std::string& piece);

// The current time as ISO 8601 UTC ("2026-12-13T10:04:05Z").
std::string now_iso8601();

}  // namespace interp::ui
