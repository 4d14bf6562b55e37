#include "ui/state.h"

#include <algorithm>
#include <cstdio>
#include <ctime>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/model/neuron-id.h"
#include "src/model/tokenizer.h"

namespace interp::ui {

namespace {

const char* sort_name(SortKey k) {
    switch (k) {
        case SortKey::layer: return "layer";
        case SortKey::cosine: return "cosine";
        case SortKey::purity: return "purity";
        case SortKey::decision: return "decision";
        default: return "rank";
    }
}

const char* show_name(Show s) {
    return s == Show::undecided ? "undecided" : s == Show::kept ? "kept" : s == Show::rejected ? "rejected" : "all";
}

template <typename E>
E parse_name(const std::string& value, std::initializer_list<E> values, const char* (*name)(E), const std::string& where) {
    for (E e : values)
        if (value == name(e)) return e;
    fail(where, ": unknown value '", value, "'");
}

// Optional session fields: the fallback when absent, an Error naming `where` when of the wrong type.
std::string text_or(const nlohmann::json& obj, const char* key, const std::string& fallback, const std::string& where) {
    return obj.contains(key) ? json_get_string(obj, key, where) : fallback;
}
bool flag_or(const nlohmann::json& obj, const char* key, bool fallback, const std::string& where) {
    return obj.contains(key) ? json_get_bool(obj, key, where) : fallback;
}

bool contains_text(const std::string& haystack, const std::string& needle) {
    return std::search(haystack.begin(), haystack.end(), needle.begin(), needle.end(),
                       [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b)); }) !=
           haystack.end();
}

}  // namespace

std::string piece_display(const std::string& piece) {
    if (piece == "<0x0A>") return "\xe2\x8f\x8e";  // ⏎
    if (piece == "<0x09>") return "\xe2\x86\x92";  // →
    if (piece == "<0x20>") return "\xc2\xb7";      // ·
    std::string out;
    for (size_t i = 0; i < piece.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(piece[i]);
        if (piece.compare(i, 3, "\xe2\x96\x81") == 0) {  // ▁, SentencePiece's word marker
            out += "\xc2\xb7";
            i += 2;
        } else if (c == ' ') out += "\xc2\xb7";
        else if (c == '\n') out += "\xe2\x8f\x8e";
        else if (c == '\t') out += "\xe2\x86\x92";
        else out += static_cast<char>(c);
    }
    return model::piece_escape_controls(out);  // the remaining control bytes as \xNN
}

std::string row_name(const Neuron& n) { return cat("L", neuron_name(n.layer, n.index)); }  // cat: GCC 12 warns of "L" + string (-Wrestrict)

void State::set_candidates(Candidates cand, const std::string& path) {
    candidates_path_ = path;
    install(std::move(cand));
}

void State::install(Candidates cand) {
    std::vector<std::string> times(cand.neurons.size());
    for (size_t i = 0; i < cand.neurons.size(); ++i) {  // decisions on neurons that stay carry over
        Neuron& n = cand.neurons[i];
        const int64_t old = find(n.layer, n.index);
        n.decision = old < 0 ? Verdict::undecided : candidates_.neurons[old].decision;
        n.reason = old < 0 ? "" : candidates_.neurons[old].reason;
        if (old >= 0) times[i] = decided_at_[old];
    }
    const std::string selected = selected_ >= 0 ? row_name(rows()[selected_]) : "";
    candidates_ = std::move(cand);
    decided_at_ = std::move(times);
    by_neuron_.clear();
    for (size_t i = 0; i < rows().size(); ++i) by_neuron_[rows()[i].layer << 32 | rows()[i].index] = static_cast<int64_t>(i);
    selected_ = find_name(selected);
    if (selected_ < 0 && !rows().empty()) selected_ = 0;
    refresh_view();
}

const Candidates& State::adopt_match(Candidates fresh, const std::string& path) {
    for (const Neuron& n : rows()) {
        if (n.decision == Verdict::undecided) continue;
        const bool present = std::any_of(fresh.neurons.begin(), fresh.neurons.end(),
                                         [&](const Neuron& f) { return f.layer == n.layer && f.index == n.index; });
        if (!present) fresh.neurons.push_back(n);
    }
    set_candidates(std::move(fresh), path);
    unexported_ = unexported_ || count(Verdict::keep) + count(Verdict::reject) > 0;
    autosave();
    return candidates_;
}

int64_t State::find(int64_t layer, int64_t index) const {
    if (layer < 0 || index < 0 || layer > INT32_MAX || index > INT32_MAX) return -1;  // none is a candidate
    auto it = by_neuron_.find(layer << 32 | index);
    return it == by_neuron_.end() ? -1 : it->second;
}

int64_t State::find_name(const std::string& name) const {
    const auto neuron = model::neuron_id_parse(name);
    return neuron ? find(neuron->layer, neuron->index) : -1;
}

void State::decide(int64_t row, Verdict v, const std::string& reason) {
    if (row < 0 || row >= static_cast<int64_t>(rows().size())) return;
    Neuron& n = candidates_.neurons[row];
    if (n.decision == v && n.reason == reason) return;
    n.decision = v;
    n.reason = v == Verdict::undecided ? "" : reason;
    decided_at_[row] = utc_now_iso8601();
    unexported_ = true;
    if (params_.show != Show::all || params_.sort == SortKey::decision) refresh_view();
    autosave();
}

void State::set_reason(int64_t row, const std::string& reason) {
    if (row < 0 || row >= static_cast<int64_t>(rows().size()) || rows()[row].decision == Verdict::undecided) return;
    decide(row, rows()[row].decision, reason);
}

int64_t State::count(Verdict v) const {
    return std::count_if(rows().begin(), rows().end(), [&](const Neuron& n) { return n.decision == v; });
}

std::vector<Decision> State::decisions() const {
    std::vector<Decision> out;
    for (size_t i = 0; i < rows().size(); ++i) {
        const Neuron& n = rows()[i];
        if (n.decision != Verdict::undecided) out.push_back({n.layer, n.index, n.decision == Verdict::keep, n.reason, decided_at_[i]});
    }
    return out;
}

void State::set_view(const ViewParams& p) {
    params_ = p;
    refresh_view();
}

void State::refresh_view() {
    view_.clear();
    view_.reserve(rows().size());
    for (size_t i = 0; i < rows().size(); ++i) {
        const Neuron& r = rows()[i];
        if (r.layer < params_.layer_min || r.layer > params_.layer_max) continue;
        if (params_.show == Show::undecided && r.decision != Verdict::undecided) continue;
        if (params_.show == Show::kept && r.decision != Verdict::keep) continue;
        if (params_.show == Show::rejected && r.decision != Verdict::reject) continue;
        if (!params_.text.empty()) {
            bool hit = contains_text(row_name(r), params_.text) || contains_text(r.matched_token, params_.text);
            for (size_t j = 0; j < r.top_tokens.size() && !hit; ++j) hit = contains_text(r.top_tokens[j].piece, params_.text);
            if (!hit) continue;
        }
        view_.push_back(static_cast<int32_t>(i));
    }
    auto key = [&](int32_t i) -> double {
        const Neuron& r = rows()[i];
        switch (params_.sort) {
            case SortKey::layer: return static_cast<double>(r.layer) * 1e7 + r.index;
            case SortKey::cosine: return r.cosine;
            case SortKey::purity: return r.purity;
            case SortKey::decision: return static_cast<double>(r.decision);
            default: return i;
        }
    };
    std::stable_sort(view_.begin(), view_.end(), [&](int32_t a, int32_t b) {
        const double ka = key(a), kb = key(b);
        if (ka != kb) return params_.descending ? ka > kb : ka < kb;
        return a < b;  // ties in candidate order
    });
}

void State::select(int64_t row) { selected_ = row >= 0 && row < static_cast<int64_t>(rows().size()) ? row : -1; }

int64_t State::selected_position() const {
    auto it = std::find(view_.begin(), view_.end(), static_cast<int32_t>(selected_));
    return it == view_.end() ? -1 : it - view_.begin();
}

void State::move_selection(int64_t delta) {
    if (view_.empty()) return;
    const int64_t at = selected_position();
    const int64_t last = static_cast<int64_t>(view_.size()) - 1;
    const int64_t to = at < 0 ? (delta >= 0 ? 0 : last) : std::clamp(at + delta, int64_t(0), last);
    selected_ = view_[to];
}

void State::select_next_undecided() {
    const int64_t at = selected_position();
    for (size_t step = 1; step <= view_.size(); ++step) {
        const size_t p = (static_cast<size_t>(std::max<int64_t>(at, 0)) + step) % view_.size();
        if (rows()[view_[p]].decision == Verdict::undecided) {
            selected_ = view_[p];
            return;
        }
    }
}

nlohmann::ordered_json State::session_json() const {
    const ViewParams& p = params_;
    return {{"schema", "interp.ui_session/1"},
            {"model", {{"fingerprint", fingerprint()}}},
            {"candidates", candidates_path_},
            {"export", export_path_},
            {"decisions", decisions_to_json(decisions())},
            {"unexported_changes", unexported_},
            {"ui", {{"selected", selected_ >= 0 ? row_name(rows()[selected_]) : ""},
                    {"sort", sort_name(p.sort)},
                    {"descending", p.descending},
                    {"filter", p.text},
                    {"layers", {p.layer_min, std::min<int64_t>(p.layer_max, 1 << 30)}},
                    {"show", show_name(p.show)}}}};
}

void State::session_save() const {
    if (!session_path_.empty()) json_write_file(session_path_, session_json());
}

void State::autosave() { session_save(); }

void State::session_load(const std::string& path) {
    session_path_ = path;
    const nlohmann::json j = json_read_file(path);
    if (!j.is_object() || j.value("schema", nlohmann::json()) != "interp.ui_session/1")
        fail(path, ": not a workbench session (schema must be \"interp.ui_session/1\")");
    if (!j.contains("model")) fail(path, ": 'model' is missing");
    const std::string fingerprint = json_get_string(j["model"], "fingerprint", path + ": model");
    if (fingerprint != this->fingerprint())
        fail(path, ": session made for another model (fingerprint ", fingerprint, "; the candidates ", candidates_path_,
             " are for ", this->fingerprint(), ")");
    if (!j.contains("decisions")) fail(path, ": decisions: missing");
    const std::vector<Decision> decided = decisions_from_json(nlohmann::ordered_json(j["decisions"]), path, "decisions");
    decisions_check_candidates(decided, path, candidates_, candidates_path_);
    std::vector<Neuron> rows = this->rows();
    std::vector<std::string> times(rows.size());
    for (Neuron& r : rows) r.decision = Verdict::undecided, r.reason.clear();
    for (const Decision& d : decided) {
        const int64_t row = find(d.layer, d.index);
        rows[row].decision = d.keep ? Verdict::keep : Verdict::reject;
        rows[row].reason = d.reason;
        times[row] = d.time;
    }
    ViewParams p;
    int64_t selected = selected_;
    if (j.contains("ui") && j["ui"].is_object()) {
        const auto& u = j["ui"];
        const std::string where = path + ": ui";
        p.sort = parse_name(text_or(u, "sort", "rank", where), {SortKey::rank, SortKey::layer, SortKey::cosine, SortKey::purity, SortKey::decision},
                            sort_name, where + ".sort");
        p.show = parse_name(text_or(u, "show", "all", where), {Show::all, Show::undecided, Show::kept, Show::rejected}, show_name, where + ".show");
        p.descending = flag_or(u, "descending", false, where);
        p.text = text_or(u, "filter", "", where);
        if (u.contains("layers")) {
            const auto& l = u["layers"];
            if (!l.is_array() || l.size() != 2 || !l[0].is_number_integer() || !l[1].is_number_integer())
                fail(where, ".layers: expected [first, last] (two integers)");
            p.layer_min = l[0].get<int64_t>();
            p.layer_max = l[1].get<int64_t>();
        }
        const int64_t row = find_name(text_or(u, "selected", "", where));
        if (row >= 0) selected = row;
    }
    candidates_.neurons = std::move(rows);
    decided_at_ = std::move(times);
    unexported_ = flag_or(j, "unexported_changes", false, path);
    const std::string exported = text_or(j, "export", "", path);
    if (export_path_.empty()) export_path_ = exported;
    selected_ = selected;
    set_view(p);
}

NeuronSet State::export_set() {
    if (export_path_.empty()) fail("export: no export path (give --out)");
    if (count(Verdict::undecided) == static_cast<int64_t>(rows().size()) && !filter_params.automatic)
        fail("export: nothing decided yet (keep or drop a candidate, or tick 'auto-decide the rest')");
    FilterParams fp = filter_params;
    fp.decisions_path = session_path_;
    const NeuronSet set = filter_candidates(candidates_, candidates_path_, decisions(), fp);
    neuron_set_write(export_path_, set);
    unexported_ = false;
    autosave();
    return set;
}

}  // namespace interp::ui
