#include "ui/panels.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <functional>

#include <imgui.h>
#include <imgui_stdlib.h>

#include "src/core/error.h"
#include "ui/backend.h"
#include "ui/draw.h"
#include "ui/evidence-panel.h"
#include "ui/step-view.h"

namespace interp::ui {

namespace {

ImVec4 verdict_colour(Verdict v) { return v == Verdict::keep ? kKeep : v == Verdict::reject ? kReject : kUndecided; }
const char* verdict_label(Verdict v) {
    return v == Verdict::keep ? "\xe2\x9c\x93 keep" : v == Verdict::reject ? "\xe2\x9c\x97 drop" : "\xe2\x97\x8b undecided";
}

void fixed_window(const char* title, ImVec2 pos, ImVec2 size) {
    ImGui::SetNextWindowPos(pos, ImGuiCond_Always);
    ImGui::SetNextWindowSize(size, ImGuiCond_Always);
    ImGui::Begin(title, nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse |
                                     ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoBringToFrontOnFocus);
}

std::string with_commas(int64_t n) {
    std::string s = std::to_string(n), out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (i && (s.size() - i) % 3 == 0) out += ',';
        out += s[i];
    }
    return out;
}

std::string short_path(const std::string& p) {
    const std::filesystem::path path(p);
    return path.has_parent_path() ? path.parent_path().filename().string() + "/" + path.filename().string() : p;
}

ImFont* mono_font() {
    ImGuiIO& io = ImGui::GetIO();
    return io.Fonts->Fonts.Size > 1 ? io.Fonts->Fonts[1] : nullptr;
}

}  // namespace

void text_mono(const std::string& s, const ImVec4* colour) {
    if (ImFont* f = mono_font()) ImGui::PushFont(f);
    if (colour) ImGui::TextColored(*colour, "%s", s.c_str());
    else ImGui::TextUnformatted(s.c_str());
    if (mono_font()) ImGui::PopFont();
}

float text_mono_width(const std::string& s) {
    if (ImFont* f = mono_font()) ImGui::PushFont(f);
    const float w = ImGui::CalcTextSize(s.c_str()).x;
    if (mono_font()) ImGui::PopFont();
    return w;
}

void track_item(WidgetMap& widgets, const std::string& label) {
    if (!ImGui::IsItemVisible()) return;
    const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
    widgets.record(label, {a.x, a.y, b.x, b.y});
}

void bar(float fraction, const ImVec4& colour, float right) {
    ImGui::PushStyleColor(ImGuiCol_PlotHistogram, colour);
    ImGui::ProgressBar(std::clamp(fraction, 0.0f, 1.0f), ImVec2(-right, ImGui::GetTextLineHeight() * 0.8f), "");
    ImGui::PopStyleColor();
}

void fonts_load(float pixels) {
    ImGuiIO& io = ImGui::GetIO();
    static const ImWchar ranges[] = {
        0x0020, 0x00FF,  // Basic Latin, Latin-1 (· U+00B7)
        0x0100, 0x024F,  // Latin Extended-A and -B
        0x0370, 0x03FF,  // Greek
        0x0400, 0x04FF,  // Cyrillic
        0x2000, 0x206F,  // General Punctuation (…)
        0x2190, 0x21FF,  // Arrows (↑ ↓ →)
        0x2300, 0x23FF,  // Miscellaneous Technical (⏎)
        0x2500, 0x25FF,  // Box Drawing, Block Elements (▁), Geometric Shapes (○ ●)
        0x2700, 0x27BF,  // Dingbats (✓ ✗)
        0,
    };
    const char* sans = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
    const char* mono = "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf";
    if (!std::filesystem::exists(sans) || !std::filesystem::exists(mono)) {
        warn(cat("ui: ", sans, " or ", mono, " is missing (install fonts-dejavu-core); using ImGui's built-in font"));
        io.Fonts->AddFontDefault();
        return;
    }
    io.Fonts->AddFontFromFileTTF(sans, pixels, nullptr, ranges);
    io.Fonts->AddFontFromFileTTF(mono, pixels, nullptr, ranges);
}

void style_apply() {
    ImGui::StyleColorsDark();
    ImGuiStyle& s = ImGui::GetStyle();
    s.WindowRounding = 0;
    s.FrameRounding = 3;
    s.WindowBorderSize = 1;
    s.WindowPadding = ImVec2(10, 8);
    s.ItemSpacing = ImVec2(8, 5);
    s.CellPadding = ImVec2(6, 2);
    s.Colors[ImGuiCol_WindowBg] = ImVec4(0.11f, 0.12f, 0.14f, 1);
    s.Colors[ImGuiCol_TitleBg] = s.Colors[ImGuiCol_TitleBgActive] = ImVec4(0.16f, 0.20f, 0.28f, 1);
    s.Colors[ImGuiCol_Header] = ImVec4(0.22f, 0.36f, 0.56f, 0.85f);
    s.Colors[ImGuiCol_PlotHistogram] = kMuted;
}

Panels::Panels(State& state, const Workspace* ws) : state_(state), ws_(ws) {
    const Concept& subject = state_.candidates().subject;
    concept_name_ = subject.name;
    for (const auto& w : subject.words) concept_tokens_.append(concept_tokens_.empty() ? "" : ",").append(w);
    match_k_ = static_cast<int>(std::clamp<int64_t>(state_.candidates().parameters.k, 1, 1000));
    const ViewParams& p = state_.view_params();
    filter_text_ = p.text;
    layer_range_[0] = static_cast<int>(p.layer_min);
    layer_range_[1] = static_cast<int>(std::min<int64_t>(p.layer_max, ws_ ? ws_->checkpoint().config().n_layers - 1 : 1 << 20));
    if (!ws_ && p.layer_max >= (1 << 30)) {
        for (const Neuron& r : state_.rows()) layer_range_[1] = std::max(layer_range_[1], static_cast<int>(r.layer));
    }
    show_ = static_cast<int>(p.show);
}

void Panels::track(const std::string& label) { track_item(widgets_, label); }

void Panels::set_status(std::string message, bool error) {
    status_ = std::move(message);
    status_error_ = error;
}

bool Panels::select_name(const std::string& name) {
    const int64_t row = state_.find_name(name);
    if (row < 0) return false;
    state_.select(row);
    if (state_.selected_position() < 0) {  // filtered out: show everything so that it is in the list
        ViewParams all;
        all.sort = state_.view_params().sort;
        all.descending = state_.view_params().descending;
        state_.set_view(all);
        filter_text_.clear();
        show_ = 0;
    }
    scroll_to_selection_ = true;
    return true;
}

void Panels::request_quit() {
    if (!state_.unexported_changes() || quit_asked_) {
        quit_ = true;
        return;
    }
    quit_asked_ = true;
    open_quit_dialog_ = true;  // opened inside the next frame
}

void Panels::focus_neuron(int64_t layer, int64_t index) {
    const int64_t row = state_.find(layer, index);
    if (row >= 0) {
        state_.select(row);
        scroll_to_selection_ = true;
        return;
    }
    focus_ = {layer, index, -1};
    focus_tokens_ = ws_ ? ws_->top_tokens(layer, index) : std::vector<PieceProb>{};
    neighbours_ = ws_ ? ws_->neighbours(layer, index, 8) : std::vector<NeuronHit>{};
    bottom_ = ws_ ? ws_->bottom_tokens(layer, index, 8) : std::vector<Workspace::PieceLogit>{};
    reason_buffer_.clear();
}

void Panels::sync_focus() {
    if (state_.selected() == synced_selection_) return;
    synced_selection_ = state_.selected();
    scroll_to_selection_ = true;
    if (synced_selection_ < 0) {
        focus_ = {};
        neighbours_.clear();
        bottom_.clear();
        return;
    }
    const Neuron& r = state_.rows()[synced_selection_];
    focus_ = {r.layer, r.index, synced_selection_};
    focus_tokens_.clear();
    reason_buffer_ = r.reason;
    neighbours_.clear();
    bottom_.clear();
    if (ws_ && ws_->in_cache(r.layer, r.index)) {
        neighbours_ = ws_->neighbours(r.layer, r.index, 8);
        bottom_ = ws_->bottom_tokens(r.layer, r.index, 8);
    }
}

void Panels::apply_decision(Verdict v) {
    if (focus_.row < 0) {
        set_status("only candidates can be kept or dropped", true);
        return;
    }
    state_.decide(focus_.row, v, reason_buffer_);
    if (v == Verdict::undecided) reason_buffer_.clear();
    const Neuron& r = state_.rows()[focus_.row];
    set_status(cat(row_name(r), ": ", v == Verdict::keep ? "kept" : v == Verdict::reject ? "dropped" : "undecided",
                   state_.session_path().empty() ? "" : " (autosaved)"));
    if (v == Verdict::reject) focus_reason_ = true;  // say why
}

void Panels::save_session() {
    try {
        state_.session_save();
        set_status("session saved to " + state_.session_path());
    } catch (const Error& e) {
        set_status(e.what(), true);
    }
}

void Panels::do_export() {
    try {
        const auto set = state_.export_set();
        set_status(cat("exported ", set.neurons.size(), set.neurons.size() == 1 ? " neuron to " : " neurons to ", state_.export_path()));
    } catch (const Error& e) {
        set_status(e.what(), true);
    }
}

void Panels::run_match() {
    if (!ws_) return;
    std::vector<std::string> words;
    for (size_t start = 0; start <= concept_tokens_.size();) {
        size_t comma = concept_tokens_.find(',', start);
        if (comma == std::string::npos) comma = concept_tokens_.size();
        const size_t first = concept_tokens_.find_first_not_of(' ', start);
        const size_t last = concept_tokens_.find_last_not_of(' ', comma - 1);
        if (first < comma && last != std::string::npos && last >= first) words.push_back(concept_tokens_.substr(first, last - first + 1));
        start = comma + 1;
    }
    try {
        MatchParams mp;
        mp.k = std::max(1, match_k_);
        const Candidates& adopted = state_.adopt_match(ws_->match(concept_name_, words, mp), state_.candidates_path());
        candidates_write(state_.candidates_path(), adopted);
        synced_selection_ = -2;
        set_status(cat("matched ", words.size(), " tokens: ", adopted.neurons.size(), " candidates (written to ",
                       state_.candidates_path(), ")"));
    } catch (const Error& e) {
        set_status(e.what(), true);
    }
}

void Panels::run_token_search() {
    if (!ws_ || search_text_.empty()) return;
    try {
        search_hits_ = ws_->token_search(search_text_, 20);
        search_note_ = cat(search_hits_.size(), " nearest neurons to '", search_text_, "' (", ws_->search_mode(), " search)");
    } catch (const Error& e) {
        search_hits_.clear();
        search_note_ = e.what();
    }
}

void Panels::shortcuts() {
    ImGuiIO& io = ImGui::GetIO();
    const bool popup = ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopup);
    if (io.KeyCtrl) {
        if (ImGui::IsKeyPressed('Q', false)) request_quit();
        if (popup) return;
        if (ImGui::IsKeyPressed('E', false)) do_export();
        if (ImGui::IsKeyPressed('S', false)) save_session();
        if (ImGui::IsKeyPressed('F', false)) focus_search_ = true;
        return;
    }
    if (popup || io.WantTextInput) return;
    const int64_t page = 20;
    if (ImGui::IsKeyPressed(key::down)) state_.move_selection(1);
    if (ImGui::IsKeyPressed(key::up)) state_.move_selection(-1);
    if (ImGui::IsKeyPressed(key::page_down)) state_.move_selection(page);
    if (ImGui::IsKeyPressed(key::page_up)) state_.move_selection(-page);
    if (ImGui::IsKeyPressed(key::home, false)) state_.move_selection(-static_cast<int64_t>(state_.view().size()));
    if (ImGui::IsKeyPressed(key::end, false)) state_.move_selection(static_cast<int64_t>(state_.view().size()));
    sync_focus();
    if (ImGui::IsKeyPressed('K', false)) apply_decision(Verdict::keep);
    if (ImGui::IsKeyPressed('D', false)) apply_decision(Verdict::reject);
    if (ImGui::IsKeyPressed('U', false)) apply_decision(Verdict::undecided);
    if (ImGui::IsKeyPressed('R', false)) focus_reason_ = true;
    if (ImGui::IsKeyPressed('N', false)) state_.select_next_undecided();
    if (ImGui::IsKeyPressed('/', false)) focus_filter_ = true;
}

void Panels::draw() {
    sync_focus();
    shortcuts();
    sync_focus();
    const ImVec2 d = ImGui::GetIO().DisplaySize;
    const float line = ImGui::GetFrameHeightWithSpacing();
    const float bar = line + 6;
    const float h = d.y - bar;
    const float lw = std::max(440.0f, std::floor(d.x * 0.44f));
    const float model_h = line * 4 + 34, concept_h = line * 3 + 38;

    fixed_window("Model", ImVec2(0, 0), ImVec2(lw, model_h));
    panel_model();
    ImGui::End();
    fixed_window("Concept", ImVec2(0, model_h), ImVec2(lw, concept_h));
    panel_concept();
    ImGui::End();
    fixed_window("Candidates", ImVec2(0, model_h + concept_h), ImVec2(lw, h - model_h - concept_h));
    panel_candidates();
    ImGui::End();
    // The step view needs the whole height: the token search and the export wait behind it.
    const bool tall = tab_ != Tab::tokens;
    const float detail_h = tall ? h : std::floor(h * 0.60f), rw = d.x - lw;
    fixed_window("Neuron", ImVec2(lw, 0), ImVec2(rw, detail_h));
    panel_detail();
    ImGui::End();
    if (!tall) {
        const float search_w = std::floor(rw * 0.55f);
        fixed_window("Token search", ImVec2(lw, detail_h), ImVec2(search_w, h - detail_h));
        panel_search();
        ImGui::End();
        fixed_window("Session and export", ImVec2(lw + search_w, detail_h), ImVec2(rw - search_w, h - detail_h));
        panel_export();
        ImGui::End();
    }
    ImGui::SetNextWindowPos(ImVec2(0, h), ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(d.x, bar), ImGuiCond_Always);
    ImGui::Begin("##status", nullptr, ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                                          ImGuiWindowFlags_NoBringToFrontOnFocus);
    status_bar();
    ImGui::End();
    quit_dialog();
}

void Panels::draw_candidate_list_only() {
    sync_focus();
    shortcuts();
    const ImVec2 d = ImGui::GetIO().DisplaySize;
    fixed_window("Candidates", ImVec2(0, 0), d);
    panel_candidates();
    ImGui::End();
}

void Panels::panel_model() {
    if (!ws_) {
        ImGui::TextDisabled("no model loaded");
        return;
    }
    const model::Checkpoint& ck = ws_->checkpoint();
    const model::LlamaConfig& c = ck.config();
    const ProjectionCache& cache = ws_->cache();
    ImGui::Text("%s", ck.dir().c_str());
    ImGui::SameLine();
    ImGui::TextDisabled("%s", ck.fingerprint().c_str());
    const double parameters = static_cast<double>(ck.parameter_count());
    const bool billions = parameters >= 1e9;  // a small model's count would read "0.00 B"
    ImGui::Text("%lld layers  d_model %lld  d_ff %lld  vocab %lld  %s  %.2f %s parameters", static_cast<long long>(c.n_layers),
                static_cast<long long>(c.d_model), static_cast<long long>(c.d_ff), static_cast<long long>(c.vocab_size),
                ck.mixed_dtypes() ? "mixed dtypes" : std::string(dtype_name(ck.dtype())).c_str(),
                parameters / (billions ? 1e9 : 1e6), billions ? "B" : "M");
    ImGui::Text("cache %s: %s neurons, layers %lld-%lld, top-%lld", short_path(cache.path()).c_str(),
                with_commas(cache.rows()).c_str(), static_cast<long long>(cache.layer_begin()),
                static_cast<long long>(cache.layer_end() - 1), static_cast<long long>(cache.k()));
    const bool indexed = ws_->search_mode() == "index";
    ImGui::TextColored(indexed ? kAccent : kMuted, "%s", indexed ? "neighbour search: hnswlib index beside the cache"
                                                                 : "neighbour search: exact (interp index build makes an index)");
}

void Panels::panel_concept() {
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Name");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(110);
    ImGui::InputText("##concept-name", &concept_name_);
    track("Concept name");
    ImGui::SameLine();
    ImGui::TextUnformatted("k");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    ImGui::InputInt("##k", &match_k_);
    match_k_ = std::clamp(match_k_, 1, 1000);
    ImGui::SameLine();
    const bool run = ImGui::Button("Run match");
    track("Run match");
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Tokens");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(-1);
    const bool enter = ImGui::InputTextWithHint("##concept-tokens", "comma-separated words, e.g. up,down,left,right", &concept_tokens_,
                                                ImGuiInputTextFlags_EnterReturnsTrue);
    track("Concept tokens");
    if ((run || enter) && ws_) run_match();
    // The queries of the current candidates, as the tokenizer split them.
    const std::vector<ConceptQuery>& queries = state_.candidates().queries;
    if (queries.empty()) {
        ImGui::TextDisabled("no concept matched yet: name tokens and press Run match (or Enter)");
        return;
    }
    ImGui::TextDisabled("queries:");
    for (const auto& q : queries) {
        std::string pieces;
        for (const auto& p : q.pieces) pieces.append(pieces.empty() ? "" : "+").append(piece_display(p));
        ImGui::SameLine();
        text_mono(pieces, q.split ? &kReject : &kAccent);
    }
}

void Panels::panel_candidates() {
    ViewParams p = state_.view_params();
    bool changed = false;
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Filter");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(130);
    if (focus_filter_) ImGui::SetKeyboardFocusHere(), focus_filter_ = false;
    if (ImGui::InputTextWithHint("##filter", "token or L9:117", &filter_text_)) p.text = filter_text_, changed = true;
    track("Filter");
    ImGui::SameLine();
    ImGui::TextUnformatted("Layers");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(110);
    if (ImGui::DragIntRange2("##layers", &layer_range_[0], &layer_range_[1], 0.2f, 0, 1 << 16)) {
        p.layer_min = layer_range_[0], p.layer_max = layer_range_[1], changed = true;
    }
    track("Layers");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(-1);
    const char* shows[] = {"all", "undecided", "kept", "dropped"};
    if (ImGui::Combo("##show", &show_, shows, 4)) p.show = static_cast<Show>(show_), changed = true;
    track("Show");
    if (changed) state_.set_view(p);
    ImGui::TextDisabled("%s of %s candidates", with_commas(static_cast<int64_t>(state_.view().size())).c_str(),
                        with_commas(static_cast<int64_t>(state_.rows().size())).c_str());
    ImGui::SameLine();
    ImGui::TextColored(kKeep, "%lld kept", static_cast<long long>(state_.count(Verdict::keep)));
    ImGui::SameLine();
    ImGui::TextColored(kReject, "%lld dropped", static_cast<long long>(state_.count(Verdict::reject)));
    ImGui::SameLine();
    ImGui::TextColored(kUndecided, "%lld undecided", static_cast<long long>(state_.count(Verdict::undecided)));
    candidate_table(ImGui::GetContentRegionAvail().y);
}

namespace {

ImGuiTableColumnFlags sort_flags(const ViewParams& p, SortKey k, bool prefer_descending) {
    ImGuiTableColumnFlags f = prefer_descending ? ImGuiTableColumnFlags_PreferSortDescending : 0;
    if (p.sort == k) f |= ImGuiTableColumnFlags_DefaultSort | (p.descending ? ImGuiTableColumnFlags_PreferSortDescending : 0);
    return f;
}

void setup_candidate_columns(const ViewParams& p) {
    ImGui::TableSetupScrollFreeze(0, 1);
    ImGui::TableSetupColumn("#", sort_flags(p, SortKey::rank, false), 0, static_cast<ImGuiID>(SortKey::rank));
    ImGui::TableSetupColumn("Neuron", sort_flags(p, SortKey::layer, false), 0, static_cast<ImGuiID>(SortKey::layer));
    ImGui::TableSetupColumn("Decision", sort_flags(p, SortKey::decision, false), 0, static_cast<ImGuiID>(SortKey::decision));
    ImGui::TableSetupColumn("Token", ImGuiTableColumnFlags_NoSort);
    ImGui::TableSetupColumn("Cosine", sort_flags(p, SortKey::cosine, true), 0, static_cast<ImGuiID>(SortKey::cosine));
    ImGui::TableSetupColumn("Purity", sort_flags(p, SortKey::purity, true), 0, static_cast<ImGuiID>(SortKey::purity));
    ImGui::TableSetupColumn("Top tokens", ImGuiTableColumnFlags_NoSort | ImGuiTableColumnFlags_WidthStretch);
}

// A click on a header leaves a new sort in the table's sort specs; the view follows it.
void follow_sort_specs(State& state) {
    ImGuiTableSortSpecs* specs = ImGui::TableGetSortSpecs();
    if (!specs || !specs->SpecsDirty) return;
    if (specs->SpecsCount > 0) {
        const ViewParams& p = state.view_params();
        ViewParams q = p;
        q.sort = static_cast<SortKey>(specs->Specs[0].ColumnUserID);
        q.descending = specs->Specs[0].SortDirection == ImGuiSortDirection_Descending;
        if (q.sort != p.sort || q.descending != p.descending) state.set_view(q);
    }
    specs->SpecsDirty = false;
}

// The first four top tokens, as the list's last column shows them.
std::string top_tokens_line(const Neuron& r) {
    std::string top;
    for (size_t j = 0; j < std::min<size_t>(r.top_tokens.size(), 4); ++j)
        top += (j ? "  " : "") + piece_display(r.top_tokens[j].piece);
    return top;
}

// The focused neuron's name, and for a candidate its decision and match figures.
void neuron_heading(int64_t layer, int64_t index, const Neuron* r) {
    const ImVec4 colour = r ? verdict_colour(r->decision) : kMuted;
    ImGui::TextColored(colour, "L%lld:%lld", static_cast<long long>(layer), static_cast<long long>(index));
    ImGui::SameLine();
    if (!r) {
        ImGui::TextDisabled("not a candidate (from a search): read only");
        return;
    }
    ImGui::TextColored(colour, "%s", verdict_label(r->decision));
    ImGui::SameLine();
    ImGui::TextDisabled("flat %lld   nearest to", static_cast<long long>(r->flat));
    ImGui::SameLine();
    text_mono(r->matched_token, &kAccent);
    ImGui::SameLine();
    ImGui::Text("cosine %.3f   purity %.2f   suggested: %s", r->cosine, r->purity, r->suggest_keep ? "keep" : "drop");
}

struct ShownToken {
    std::string piece;
    float p;
    bool on;  // on the concept
};

// A candidate's top tokens, or those of a searched neuron (which has no concept to be on).
std::vector<ShownToken> shown_tokens(const Neuron* r, const std::vector<PieceProb>& searched) {
    std::vector<ShownToken> shown;
    if (r) {
        for (const TopToken& t : r->top_tokens) shown.push_back({t.piece, t.prob, t.on_concept});
    } else {
        for (const auto& t : searched) shown.push_back({t.piece, t.prob, false});
    }
    return shown;
}

// Piece, a bar scaled to the largest probability, and the probability; blue when on the concept.
void probability_table(const std::vector<ShownToken>& shown) {
    float max_p = 1e-9f;
    for (const auto& s : shown) max_p = std::max(max_p, s.p);
    if (!ImGui::BeginTable("top", 3, ImGuiTableFlags_SizingFixedFit)) return;
    ImGui::TableSetupColumn("piece", ImGuiTableColumnFlags_WidthFixed, 120);
    ImGui::TableSetupColumn("bar", ImGuiTableColumnFlags_WidthStretch);
    ImGui::TableSetupColumn("p", ImGuiTableColumnFlags_WidthFixed, 50);
    for (const auto& s : shown) {
        ImGui::TableNextRow();
        ImGui::TableSetColumnIndex(0);
        text_mono(piece_display(s.piece), s.on ? &kAccent : nullptr);
        ImGui::TableSetColumnIndex(1);
        ImGui::PushStyleColor(ImGuiCol_PlotHistogram, s.on ? kAccent : kMuted);
        ImGui::ProgressBar(s.p / max_p, ImVec2(-1, ImGui::GetTextLineHeight() * 0.8f), "");
        ImGui::PopStyleColor();
        ImGui::TableSetColumnIndex(2);
        ImGui::Text("%.3f", s.p);
    }
    ImGui::EndTable();
}

// The candidate's cosine to each concept token, the matched one in blue.
void concept_cosines(const Neuron& r) {
    ImGui::TextDisabled("cosine to each concept token");
    for (const auto& [token, cosine] : r.cosines) {
        text_mono(piece_display(token));
        ImGui::SameLine(90);
        ImGui::PushStyleColor(ImGuiCol_PlotHistogram, token == r.matched_token || piece_display(token) == "\xc2\xb7" + r.matched_token ? kAccent : kMuted);
        ImGui::ProgressBar(std::max(0.0f, cosine), ImVec2(-50, ImGui::GetTextLineHeight() * 0.8f), "");
        ImGui::PopStyleColor();
        ImGui::SameLine();
        ImGui::Text("%.3f", cosine);
    }
    ImGui::Spacing();
}

}  // namespace

// TableHeadersRow, with each header recorded for scripted clicks.
void Panels::tracked_headers(int columns) {
    ImGui::TableNextRow(ImGuiTableRowFlags_Headers);
    for (int c = 0; c < columns; ++c) {
        if (!ImGui::TableSetColumnIndex(c)) continue;
        ImGui::TableHeader(ImGui::TableGetColumnName(c));
        track(ImGui::TableGetColumnName(c));
    }
}

// Once asked (a scripted select, a key), scrolls so the selection is in view.
void Panels::scroll_list_to_selection(float row_h, float height) {
    if (!scroll_to_selection_) return;
    scroll_to_selection_ = false;
    const int64_t at = state_.selected_position();
    if (at >= 0) {
        const float y = at * row_h, top = ImGui::GetScrollY(), visible = height - row_h * 2;
        if (y < top || y + row_h > top + visible) ImGui::SetScrollY(std::max(0.0f, y - visible * 0.4f));
    }
}

void Panels::candidate_row(int32_t ri, float row_h) {
    const Neuron& r = state_.rows()[ri];
    const std::string name = row_name(r);
    ImGui::TableNextRow(0, row_h);
    ImGui::TableSetColumnIndex(0);
    char rank[16];
    std::snprintf(rank, sizeof rank, "%d", ri + 1);
    ImGui::PushID(ri);
    if (ImGui::Selectable(rank, ri == state_.selected(), ImGuiSelectableFlags_SpanAllColumns)) state_.select(ri);
    ImGui::PopID();
    track(name);
    ImGui::TableSetColumnIndex(1);
    ImGui::TextColored(verdict_colour(r.decision), "%s", name.c_str());
    ImGui::TableSetColumnIndex(2);
    ImGui::TextColored(verdict_colour(r.decision), "%s", r.decision == Verdict::undecided ? "\xe2\x97\x8b" : verdict_label(r.decision));
    ImGui::TableSetColumnIndex(3);
    text_mono(r.matched_token);
    ImGui::TableSetColumnIndex(4);
    ImGui::Text("%.3f", r.cosine);
    ImGui::TableSetColumnIndex(5);
    ImGui::TextColored(r.suggest_keep ? kKeep : kUndecided, "%.2f", r.purity);
    ImGui::TableSetColumnIndex(6);
    text_mono(top_tokens_line(r));
}

void Panels::candidate_table(float height) {
    const ImGuiTableFlags flags = ImGuiTableFlags_ScrollY | ImGuiTableFlags_RowBg | ImGuiTableFlags_Sortable |
                                  ImGuiTableFlags_BordersInnerV | ImGuiTableFlags_SizingFixedFit | ImGuiTableFlags_NoSavedSettings;
    if (!ImGui::BeginTable("candidates", 7, flags, ImVec2(0, height))) return;
    setup_candidate_columns(state_.view_params());
    tracked_headers(7);
    follow_sort_specs(state_);

    const std::vector<int32_t>& view = state_.view();
    const float row_h = ImGui::GetTextLineHeight() + ImGui::GetStyle().CellPadding.y * 2;
    scroll_list_to_selection(row_h, height);
    ImGuiListClipper clipper;  // draws only the visible rows
    clipper.Begin(static_cast<int>(view.size()), row_h);
    while (clipper.Step())
        for (int i = clipper.DisplayStart; i < clipper.DisplayEnd; ++i) candidate_row(view[i], row_h);
    ImGui::EndTable();
}

void Panels::decision_buttons() {
    ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.20f, 0.45f, 0.26f, 1));
    if (ImGui::Button("Keep")) apply_decision(Verdict::keep);
    track("Keep");
    ImGui::PopStyleColor();
    ImGui::SameLine();
    ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.55f, 0.20f, 0.20f, 1));
    if (ImGui::Button("Drop")) apply_decision(Verdict::reject);
    track("Drop");
    ImGui::PopStyleColor();
    ImGui::SameLine();
    if (ImGui::Button("Undecide")) apply_decision(Verdict::undecided);
    track("Undecide");
    ImGui::SameLine();
    if (ImGui::Button("Next undecided")) state_.select_next_undecided();
    track("Next undecided");
}

// The reason of the decision on r, stored on Enter or when the field loses focus after an edit.
void Panels::reason_field(const Neuron& r) {
    ImGui::TextUnformatted("Reason");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(-1);
    if (focus_reason_) ImGui::SetKeyboardFocusHere(), focus_reason_ = false;
    const bool entered = ImGui::InputTextWithHint("##reason", "why (Enter stores it)", &reason_buffer_, ImGuiInputTextFlags_EnterReturnsTrue);
    track("Reason");
    if (!entered && !ImGui::IsItemDeactivatedAfterEdit()) return;
    if (r.decision == Verdict::undecided) set_status("decide first (K keep, D drop); the reason is used then");
    else {
        state_.set_reason(focus_.row, reason_buffer_);
        set_status(cat(row_name(r), ": reason stored"));
    }
}

void Panels::show_step(const std::string& task, uint64_t seed, int64_t step) {
    if (!step_view_) return;
    try {
        step_view_->open(task, seed, step);
        select_tab_ = static_cast<int>(Tab::step);
    } catch (const Error& e) {
        set_status(e.what(), true);
    }
}

void Panels::panel_detail() {
    if (!evidence_ && !step_view_) {
        tab_ = Tab::tokens;
        neuron_tab();
        return;
    }
    if (!ImGui::BeginTabBar("neuron-tabs")) return;
    const auto tab = [&](const char* label, Tab which) {
        const ImGuiTabItemFlags flags = select_tab_ == static_cast<int>(which) ? ImGuiTabItemFlags_SetSelected : 0;
        const bool open = ImGui::BeginTabItem(label, nullptr, flags);
        track(label);
        if (open) tab_ = which;
        return open;
    };
    if (tab("Tokens", Tab::tokens)) {
        neuron_tab();
        ImGui::EndTabItem();
    }
    if (evidence_ && tab("Evidence", Tab::evidence)) {
        if (focus_.layer < 0) ImGui::TextDisabled("select a candidate in the list (Up/Down)");
        else {
            const std::function<void(const std::string&, uint64_t, int64_t)> open = [&](const std::string& task, uint64_t seed, int64_t step) {
                show_step(task, seed, step);
            };
            evidence_->draw({focus_.layer, focus_.index}, widgets_, opens_evidence_steps_ ? open : nullptr);
        }
        ImGui::EndTabItem();
    }
    if (step_view_ && tab("Step view", Tab::step)) {
        step_view_->draw(widgets_, [&](int64_t layer, int64_t index) {
            focus_neuron(layer, index);
            select_tab_ = static_cast<int>(Tab::tokens);
        });
        if (std::string s = step_view_->take_status(); !s.empty()) set_status(std::move(s));
        ImGui::EndTabItem();
    }
    if (select_tab_ >= 0 && static_cast<int>(tab_) == select_tab_) select_tab_ = -1;
    ImGui::EndTabBar();
}

void Panels::neuron_tab() {
    if (focus_.layer < 0) {
        ImGui::TextDisabled(state_.rows().empty() ? "no candidates: run a match in the Concept panel"
                                                  : "select a candidate in the list (Up/Down)");
        return;
    }
    const Neuron* r = focus_.row >= 0 ? &state_.rows()[focus_.row] : nullptr;
    neuron_heading(focus_.layer, focus_.index, r);
    if (r) {
        decision_buttons();
        ImGui::SameLine();
        reason_field(*r);
    }
    ImGui::Separator();

    // Top tokens with probability bars; beside them the cosine to each concept query and the neighbours.
    const float avail = ImGui::GetContentRegionAvail().x;
    ImGui::BeginChild("tokens", ImVec2(avail * 0.58f, 0), false);
    ImGui::TextDisabled("top tokens (probability; blue: on the concept)");
    probability_table(shown_tokens(r, focus_tokens_));
    ImGui::EndChild();
    ImGui::SameLine();
    ImGui::BeginChild("side", ImVec2(0, 0), false);
    if (r && !r->cosines.empty()) concept_cosines(*r);
    if (!bottom_.empty()) {
        ImGui::TextDisabled("pushes down most (logit)");
        std::string line;
        for (size_t j = 0; j < bottom_.size(); ++j) {
            char value[16];
            std::snprintf(value, sizeof value, " %.3g", bottom_[j].logit);  // small models push down by hundredths
            line += piece_display(bottom_[j].piece) + value + (j % 2 ? "\n" : "   ");
        }
        text_mono(line);
        ImGui::Spacing();
    }
    ImGui::TextDisabled("nearest neurons%s", ws_ ? "" : " (no model)");
    hit_list("near", neighbours_);
    ImGui::EndChild();
}

void Panels::hit_list(const char* prefix, const std::vector<NeuronHit>& hits) {
    for (size_t i = 0; i < hits.size(); ++i) {
        const NeuronHit& h = hits[i];
        const int64_t row = state_.find(h.layer, h.index);
        const std::string name = cat("L", h.layer, ":", h.index);
        ImGui::PushID(prefix);
        ImGui::PushID(static_cast<int>(i));
        const ImVec4 colour = row >= 0 ? verdict_colour(state_.rows()[row].decision) : kMuted;
        ImGui::PushStyleColor(ImGuiCol_Text, colour);
        const bool clicked = ImGui::Selectable(name.c_str(), false, 0, ImVec2(90, 0));
        ImGui::PopStyleColor();
        ImGui::PopID();
        ImGui::PopID();
        track(cat(prefix, " ", name));
        if (clicked) focus_neuron(h.layer, h.index);
        ImGui::SameLine();
        ImGui::Text("%.3f", h.cosine);
        ImGui::SameLine();
        std::string top;
        if (ws_) {
            const auto tokens = ws_->top_tokens(h.layer, h.index);
            for (size_t j = 0; j < std::min<size_t>(tokens.size(), 3); ++j) top += (j ? "  " : "") + piece_display(tokens[j].piece);
        }
        text_mono(top);
    }
}

void Panels::panel_search() {
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Token");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(std::max(80.0f, ImGui::GetContentRegionAvail().x - 90));
    if (focus_search_) ImGui::SetKeyboardFocusHere(), focus_search_ = false;
    const bool enter = ImGui::InputTextWithHint("##token", "which neurons promote ...? e.g. lift", &search_text_, ImGuiInputTextFlags_EnterReturnsTrue);
    track("Token");
    ImGui::SameLine();
    const bool go = ImGui::Button("Search");
    track("Search");
    if (enter || go) run_token_search();
    if (!search_note_.empty()) ImGui::TextDisabled("%s", search_note_.c_str());
    ImGui::BeginChild("hits");
    hit_list("search", search_hits_);
    ImGui::EndChild();
}

void Panels::panel_export() {
    ImGui::TextDisabled("candidates");
    ImGui::SameLine();
    ImGui::TextUnformatted(short_path(state_.candidates_path()).c_str());
    ImGui::TextDisabled("session");
    ImGui::SameLine();
    ImGui::TextUnformatted(state_.session_path().empty() ? "(none)" : short_path(state_.session_path()).c_str());
    ImGui::TextDisabled("set");
    ImGui::SameLine();
    ImGui::TextUnformatted(state_.export_path().empty() ? "(none)" : short_path(state_.export_path()).c_str());
    int keep = static_cast<int>(state_.filter_params.keep);
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted("Keep");
    ImGui::SameLine();
    ImGui::SetNextItemWidth(90);
    if (ImGui::InputInt("##keep", &keep)) state_.filter_params.keep = std::max(1, keep);
    ImGui::SameLine();
    ImGui::Checkbox("auto-decide the rest", &state_.filter_params.automatic);
    track("auto-decide the rest");
    if (ImGui::Button("Export")) do_export();
    track("Export");
    ImGui::SameLine();
    if (ImGui::Button("Save session")) save_session();
    track("Save session");
    ImGui::SameLine();
    if (state_.unexported_changes()) ImGui::TextColored(kReject, "not exported");
    else ImGui::TextColored(kKeep, "export up to date");
}

void Panels::status_bar() {
    ImGui::AlignTextToFramePadding();
    if (!status_.empty()) {
        ImGui::TextColored(status_error_ ? kReject : kAccent, "%s", status_.c_str());
        ImGui::SameLine();
        ImGui::TextDisabled("|");
        ImGui::SameLine();
    }
    ImGui::TextDisabled("\xe2\x86\x91\xe2\x86\x93 move  K keep  D drop  U undecide  R reason  N next  / filter  "
                        "Ctrl+F search  Ctrl+E export  Ctrl+S save  Ctrl+Q quit");
}

void Panels::quit_dialog() {
    if (open_quit_dialog_) ImGui::OpenPopup("Export before quitting?"), open_quit_dialog_ = false;
    const ImVec2 d = ImGui::GetIO().DisplaySize;
    ImGui::SetNextWindowPos(ImVec2(d.x / 2, d.y / 2), ImGuiCond_Always, ImVec2(0.5f, 0.5f));
    if (!ImGui::BeginPopupModal("Export before quitting?", nullptr, ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoSavedSettings))
        return;
    ImGui::Text("Decisions changed since the last export to %s.", state_.export_path().c_str());
    ImGui::TextDisabled("They are saved in the session; the neuron set file is not up to date.");
    if (ImGui::Button("Export and quit")) {
        do_export();
        if (!state_.unexported_changes()) quit_ = true;
        ImGui::CloseCurrentPopup();
    }
    track("Export and quit");
    ImGui::SameLine();
    if (ImGui::Button("Quit without export")) quit_ = true;
    track("Quit without export");
    ImGui::SameLine();
    if (ImGui::Button("Cancel") || ImGui::IsKeyPressed(key::escape, false)) {
        quit_asked_ = false;
        ImGui::CloseCurrentPopup();
    }
    track("Cancel");
    ImGui::EndPopup();
}

}  // namespace interp::ui
