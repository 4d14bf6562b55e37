// The workbench's state without a screen: sorting, filtering, decisions, the session file.
#include "ui/state.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "src/core/json-file.h"

using namespace interp;
using namespace interp::ui;
using nlohmann::json;

namespace {

// Five candidates of model "fp:a" in cosine order, as interp match writes them.
nlohmann::ordered_json candidates_json() {
    using json = nlohmann::ordered_json;
    json neurons = json::array();
    const struct {
        int layer, index;
        double cosine, purity;
        const char* token;
        const char* top;
    } rows[] = {{9, 117, 0.99, 0.95, "up", "\xe2\x96\x81up"},
                {4, 3, 0.90, 0.30, "down", "\xe2\x96\x81" "colour"},
                {12, 610, 0.80, 0.99, "right", "\xe2\x96\x81right"},
                {4, 8, 0.70, 0.60, "left", "<0x0A>"},
                {15, 500, 0.60, 0.10, "down", "\xe2\x96\x81" "fast"}};
    int rank = 0;
    for (const auto& r : rows)
        neurons.push_back({{"rank", ++rank}, {"layer", r.layer}, {"index", r.index}, {"flat", r.layer * 1024 + r.index},
                           {"matched_token", r.token}, {"cosine", r.cosine}, {"cosines", {{"\xe2\x96\x81up", r.cosine}}},
                           {"purity", r.purity}, {"suggested", r.purity > 0.75 ? "keep" : "reject"},
                           {"top_tokens", {{{"id", 7 + rank}, {"piece", r.top}, {"p", 0.5}, {"on_concept", true}}}}});
    return {{"schema", "interp.candidates/1"}, {"model", {{"fingerprint", "fp:a"}}}, {"neurons", neurons}};
}

Candidates candidates() { return candidates_from_json(candidates_json(), "c.json"); }

std::vector<int32_t> view_of(const State& s) { return s.view(); }

}  // namespace

TEST_CASE("ui state: sort by cosine, layer and purity — filter by layer range, text and decision") {
    State s;
    s.set_candidates(candidates(), "c.json");
    CHECK(view_of(s) == std::vector<int32_t>{0, 1, 2, 3, 4});  // candidate order
    ViewParams p;
    p.sort = SortKey::purity;
    p.descending = true;
    s.set_view(p);
    CHECK(view_of(s) == std::vector<int32_t>{2, 0, 3, 1, 4});
    p.sort = SortKey::layer;
    p.descending = false;
    s.set_view(p);
    CHECK(view_of(s) == std::vector<int32_t>{1, 3, 0, 2, 4});  // 4:3, 4:8, 9:117, 12:610, 15:500
    p.sort = SortKey::cosine;
    p.layer_min = 5, p.layer_max = 12;
    s.set_view(p);
    CHECK(view_of(s) == std::vector<int32_t>{2, 0});  // ascending cosine within layers 5-12
    p = ViewParams{};
    p.text = "COLOUR";  // a top token's piece, case-insensitive
    s.set_view(p);
    CHECK(view_of(s) == std::vector<int32_t>{1});
    p.text = "L15:";
    s.set_view(p);
    CHECK(view_of(s) == std::vector<int32_t>{4});
    p = ViewParams{};
    p.show = Show::undecided;
    s.set_view(p);
    s.decide(1, Verdict::reject, "colours");
    CHECK(view_of(s) == std::vector<int32_t>{0, 2, 3, 4});  // the view follows decisions when it filters by them
}

TEST_CASE("ui state: selection moves along the view — decisions are counted and listed in candidate order") {
    State s;
    s.set_candidates(candidates(), "c.json");
    CHECK(s.selected() == 0);
    s.move_selection(1);
    CHECK(s.selected() == 1);
    s.move_selection(100);
    CHECK(s.selected() == 4);
    s.move_selection(-1);
    CHECK(s.selected() == 3);
    CHECK(s.find_name("L12:610") == 2);
    CHECK(s.find_name("12:610") == 2);
    CHECK(s.find_name("L12:611") == -1);
    CHECK_FALSE(s.unexported_changes());
    s.decide(4, Verdict::keep, "");
    s.decide(1, Verdict::reject, "two concepts");
    s.set_reason(1, "up and colour");
    s.set_reason(0, "ignored: undecided");
    CHECK(s.unexported_changes());
    CHECK(s.count(Verdict::keep) == 1);
    CHECK(s.count(Verdict::reject) == 1);
    CHECK(s.count(Verdict::undecided) == 3);
    const auto d = s.decisions();
    REQUIRE(d.size() == 2);
    CHECK((d[0].layer == 4 && d[0].index == 3 && !d[0].keep && d[0].reason == "up and colour"));
    CHECK((d[1].layer == 15 && d[1].index == 500 && d[1].keep));
    s.select(1);
    s.select_next_undecided();
    CHECK(s.selected() == 2);
    s.decide(4, Verdict::undecided, "x");
    CHECK(s.rows()[4].reason.empty());
}

TEST_CASE("ui state: the session round-trips decisions and view — autosave on every decision — other models refused") {
    test::TempDir dir;
    const std::string session = (dir / "c.session.json").string();
    std::string decided_at;
    {
        State s;
        s.set_candidates(candidates(), "c.json");
        s.set_session_path(session);
        s.decide(2, Verdict::keep, "pure");
        CHECK(json_read_file(session)["decisions"].size() == 1);  // autosaved
        s.decide(3, Verdict::reject, "newline");
        ViewParams p;
        p.sort = SortKey::purity;
        p.descending = true;
        p.text = "o";
        s.set_view(p);
        s.select(3);
        s.session_save();
        const json j = json_read_file(session);
        CHECK(j["schema"] == "interp.ui_session/1");
        CHECK(j["model"]["fingerprint"] == "fp:a");
        CHECK(j["decisions"].size() == 2);
        CHECK(j["decisions"][1]["reason"] == "newline");
        decided_at = j["decisions"][1]["time"];
        CHECK(decided_at.size() == 20);
        CHECK(j["unexported_changes"] == true);
    }
    State r;
    r.set_candidates(candidates(), "c.json");
    r.session_load(session);
    CHECK(r.rows()[2].decision == Verdict::keep);
    CHECK(r.rows()[2].reason == "pure");
    CHECK(r.rows()[3].decision == Verdict::reject);
    CHECK(r.decisions()[1].time == decided_at);  // and the export records it
    CHECK(r.count(Verdict::undecided) == 3);
    CHECK(r.selected() == 3);
    CHECK(r.view_params().sort == SortKey::purity);
    CHECK(r.view_params().descending);
    CHECK(r.view_params().text == "o");
    CHECK(r.unexported_changes());

    Candidates other = candidates();
    other.model.fingerprint = "fp:b";
    State o;
    o.set_candidates(other, "other.json");
    const std::string err = test::error_of([&] { o.session_load(session); });
    CHECK(err.find(session) != std::string::npos);
    CHECK(err.find("another model") != std::string::npos);
}

TEST_CASE("ui state: malformed sessions and candidates give one line naming the file") {
    test::TempDir dir;
    State s;
    s.set_candidates(candidates(), "c.json");
    const auto path = dir / "bad.session.json";
    auto check = [&](const std::string& text, const std::string& expected) {
        CAPTURE(text);
        test::write_file(path, text);
        const std::string err = test::error_of([&] { s.session_load(path.string()); });
        CHECK(err.find(path.string()) == 0);
        CHECK(err.find(expected) != std::string::npos);
        CHECK(err.find('\n') == std::string::npos);
    };
    check("{not json", "not valid JSON");
    check("[]", "interp.ui_session/1");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}})", "decisions");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [{"layer": 9, "index": 117, "decision": "maybe"}]})",
          "decisions[0].decision: 'maybe' must be \"keep\" or \"reject\"");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [{"layer": 9, "index": 117, "decision": "keep"}, {"layer": "x", "index": 3, "decision": "keep"}]})",
          "decisions[1].layer: expected an integer");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [{"layer": 9, "index": 117, "decision": "keep"}, {"layer": 9, "index": 117, "decision": "reject"}]})",
          "decisions[1]: neuron 9:117 already decided in decisions[0]");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": {}})", "decisions: expected a list");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [{"layer": 1, "index": 2, "decision": "keep"}]})",
          "decisions[0]: neuron 1:2 is not among the candidates in c.json");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [], "ui": {"sort": "colour"}})",
          "ui.sort: unknown value 'colour'");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [], "ui": {"sort": 3}})",
          "ui: 'sort' must be a string");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [], "ui": {"layers": [1, "x"]}})",
          "ui.layers: expected [first, last]");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [], "unexported_changes": 1})",
          "'unexported_changes' must be true or false");
    check(R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "fp:a"}, "decisions": [{"layer": 9, "index": 117, "decision": "keep", "time": 5}]})",
          "decisions[0].time: expected a string");
    nlohmann::ordered_json c = candidates_json();
    c["neurons"][1].erase("cosine");
    CHECK(test::error_of([&] { candidates_from_json(c, "cand.json"); }) == "cand.json: neurons[1].cosine: missing");
}

TEST_CASE("ui state: a fresh match keeps every decision — pieces show their whitespace") {
    State s;
    s.set_candidates(candidates(), "c.json");
    s.decide(1, Verdict::reject, "colours");
    s.decide(2, Verdict::keep, "");
    Candidates fresh = candidates();
    fresh.neurons.erase(fresh.neurons.begin() + 1);  // 4:3 is not in the new match, 12:610 is
    s.adopt_match(fresh, "c.json");
    REQUIRE(s.rows().size() == 5);
    CHECK(s.rows()[s.find(12, 610)].decision == Verdict::keep);
    CHECK(s.rows()[s.find(4, 3)].decision == Verdict::reject);
    CHECK(s.rows()[s.find(4, 3)].reason == "colours");

    CHECK(piece_display("\xe2\x96\x81up") == "\xc2\xb7up");
    CHECK(piece_display("<0x0A>") == "\xe2\x8f\x8e");
    CHECK(piece_display("a\tb c") == "a\xe2\x86\x92" "b\xc2\xb7" "c");
    CHECK(piece_display(std::string("\x01", 1)) == "\\x01");
}
