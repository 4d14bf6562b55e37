// The workbench end to end through the interp binary: headless runs driven by scripts, the
// session and exported set they leave, restarts, the quit dialog, errors, and the window mode
// under Xvfb.
#include <cstdlib>

#include <stb_image.h>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/motion-fixture.h"
#include "src/core/json-file.h"
#include "src/model/synth.h"
#include "ui/step-probe.h"
#include "vla/policy-fixture.h"

using nlohmann::json;
using test::quote;

namespace {

// The motion fixture matched, and the command line of `interp ui` on it.
struct Workbench : test::MotionFixture {
    test::fs::path candidates = dir / "cand.json", session = dir / "s.json", set = dir / "set.json", shot = dir / "shot.png";
    Workbench() {
        auto r = test::run_interp("match -q --cache " + quote(cache.string()) + " --model " + quote(model.string()) +
                                  " --concept motion --out " + quote(candidates.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
    }
    std::string args() const {
        return "ui --model " + quote(model.string()) + " --cache " + quote(cache.string()) + " --candidates " +
               quote(candidates.string()) + " --session " + quote(session.string()) + " --out " + quote(set.string());
    }
    test::RunResult headless(const std::string& script_text, const std::string& extra = "") const {
        const auto script = dir / "script.json";
        test::write_file(script, script_text);
        return test::run_interp(args() + " --headless --script " + quote(script.string()) + " --screenshot " +
                                quote(shot.string()) + " " + extra);
    }
};

// (layer, index, decision, reason) of a list of decisions.
std::vector<std::tuple<int, int, std::string, std::string>> decided(const json& list) {
    std::vector<std::tuple<int, int, std::string, std::string>> out;
    for (const auto& d : list) out.emplace_back(d["layer"], d["index"], d["decision"], d.value("reason", ""));
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace

TEST_CASE("ui headless: select, drop with a reason, keep another, export — set and session hold exactly those") {
    Workbench w;
    // L5:60 is the polysemantic up+cube neuron; L4:10 the planted "up".
    auto r = w.headless(R"([{"select": "L5:60"}, {"click": "Drop"}, {"type": "up and cube"}, {"key": "Enter"},
                           {"click": "L4:10"}, {"click": "Keep"}, {"key": "Ctrl+E"}, {"wait": 2}])",
                        "--size 900x600");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::vector<std::tuple<int, int, std::string, std::string>> expected = {{4, 10, "keep", ""}, {5, 60, "reject", "up and cube"}};
    const json session = interp::json_read_file(w.session.string());
    CHECK(session["schema"] == "interp.ui_session/1");
    CHECK(decided(session["decisions"]) == expected);
    CHECK(session["unexported_changes"] == false);
    const json set = interp::json_read_file(w.set.string());
    CHECK(set["schema"] == "interp.neuron_set/1");
    CHECK(decided(set["manual_decisions"]) == expected);
    REQUIRE(set["neurons"].size() == 1);
    CHECK((set["neurons"][0]["layer"] == 4 && set["neurons"][0]["index"] == 10));
    int people = 0;
    for (const auto& c : set["considered"]) people += c["decided_by"] == "person";
    CHECK(people == 2);

    int width = 0, height = 0;
    const double variance = test::png_pixel_variance(w.shot.string(), width, height);
    CHECK(width == 900);
    CHECK(height == 600);
    CHECK(variance > 100.0);  // not blank

    // interp filter with the same decisions writes the same set (apart from where they came from).
    json list = json::array();
    for (const auto& d : set["manual_decisions"]) list.push_back(d);
    test::write_file(w.dir / "decisions.json", list.dump());
    r = test::run_interp("filter -q " + quote(w.candidates.string()) + " --decisions " + quote((w.dir / "decisions.json").string()) +
                         " --out " + quote((w.dir / "filtered.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    json filtered = interp::json_read_file((w.dir / "filtered.json").string()), exported = set;
    CHECK(exported["source"]["decisions"] == w.session.string());
    for (const char* made : {"source", "provenance"}) filtered.erase(made), exported.erase(made);
    CHECK(filtered == exported);
}

TEST_CASE("ui headless: a restart restores the decisions and the view — more decisions add to them") {
    Workbench w;
    auto r = w.headless(R"([{"select": "L3:50"}, {"key": "D"}, {"type": "left and bowl"}, {"key": "Enter"},
                           {"click": "Purity"}, {"wait": 1}])");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    json session = interp::json_read_file(w.session.string());
    CHECK(session["ui"]["sort"] == "purity");
    CHECK(session["ui"]["selected"] == "L3:50");
    CHECK(session["unexported_changes"] == true);
    // Restart: the drop is there (the list row shows it), another keep is added by keyboard.
    r = w.headless(R"([{"wait": 1}, {"select": "L6:30"}, {"key": "K"}, {"wait": 1}])");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    session = interp::json_read_file(w.session.string());
    CHECK(decided(session["decisions"]) ==
          std::vector<std::tuple<int, int, std::string, std::string>>{{3, 50, "reject", "left and bowl"}, {6, 30, "keep", ""}});
    CHECK(session["ui"]["sort"] == "purity");
    CHECK(session["ui"]["selected"] == "L6:30");
}

TEST_CASE("ui headless: token search finds the planted neuron — a new match keeps the decisions") {
    Workbench w;
    auto r = w.headless(R"([{"select": "L3:50"}, {"key": "D"}, {"click": "Token"}, {"type": "forward"}, {"key": "Enter"},
                           {"click": "search L7:40"}, {"key": "K"},
                           {"click": "Concept tokens"}, {"key": "Ctrl+A"}, {"type": "up"}, {"key": "Enter"}, {"wait": 1}])");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const json session = interp::json_read_file(w.session.string());
    CHECK(decided(session["decisions"]) ==
          std::vector<std::tuple<int, int, std::string, std::string>>{{3, 50, "reject", ""}, {7, 40, "keep", ""}});
    // The candidates file now holds the match of "up", plus the two decided neurons it lacks.
    const json cand = interp::json_read_file(w.candidates.string());
    CHECK(cand["concept"]["words"] == json::array({"up"}));
    bool up = false, kept = false;
    for (const auto& n : cand["neurons"]) {
        up = up || (n["layer"] == 4 && n["index"] == 10);
        kept = kept || (n["layer"] == 7 && n["index"] == 40);
    }
    CHECK(up);
    CHECK(kept);
}

TEST_CASE("ui headless: quitting with an unexported change asks once — the second request quits") {
    Workbench w;
    // The dialog's buttons exist only once it is open; clicking one proves that it asked.
    auto r = w.headless(R"([{"select": "L4:10"}, {"key": "K"}, {"key": "Ctrl+Q"}, {"wait": 1}, {"click": "Export and quit"}])");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(interp::json_read_file(w.set.string())["neurons"].size() == 1);
    // With the export up to date, Ctrl+Q quits at once: the click after it is never reached.
    r = w.headless(R"([{"key": "Ctrl+Q"}, {"wait": 1}, {"click": "no such widget"}])");
    CHECK_MESSAGE(r.status == 0, r.err);
    // Asked once, a second Ctrl+Q quits at once: the rest of the script is not reached.
    r = w.headless(R"([{"select": "L5:20"}, {"key": "K"}, {"key": "Ctrl+Q"}, {"wait": 1}, {"key": "Ctrl+Q"}, {"wait": 1},
                     {"click": "no such widget"}])");
    CHECK_MESSAGE(r.status == 0, r.err);
    CHECK(interp::json_read_file(w.session.string())["unexported_changes"] == true);
}

TEST_CASE("ui: bad input gets one line naming the file and the thing wrong — exit 1 (2 for usage)") {
    Workbench w;
    auto r = w.headless(R"([{"click": "Dropp"}])");
    CHECK(r.status == 1);
    CHECK(r.err.find("script.json: event 1: no widget labelled 'Dropp'") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    CHECK_FALSE(test::fs::exists(w.shot));

    r = w.headless(R"([{"select": "L1:1"}])");
    CHECK(r.status == 1);
    CHECK(r.err.find("'L1:1' is not a candidate") != std::string::npos);

    r = w.headless("[{\"tap\": 1}]");
    CHECK(r.status == 1);
    CHECK(r.err.find("script.json: event 1: unknown event 'tap'") != std::string::npos);

    test::write_file(w.session, R"({"schema": "interp.ui_session/1", "model": {"fingerprint": "xxh3:0"}, "decisions": []})");
    r = w.headless("[]");
    CHECK(r.status == 1);
    CHECK(r.err.find(w.session.string() + ": session made for another model") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);

    test::write_file(w.session, "{\"schema\": ");
    r = w.headless("[]");
    CHECK(r.status == 1);
    CHECK(r.err.find(w.session.string() + ": not valid JSON") != std::string::npos);
    test::fs::remove(w.session);

    r = w.headless("[]", "--size 12");
    CHECK(r.status == 2);
    CHECK(r.err.find("--size") != std::string::npos);
}

namespace {

// The tiny policy projected and matched, its candidates' evidence on one goal episode, and a
// script that opens the first candidate's top step in the step view and sets the candidate to 7.5.
struct StepFixture {
    const std::string policy = test::tiny_policy();
    test::TempDir tmp;
    test::fs::path cache = tmp / "p.safetensors", cand = tmp / "cand.json", evidence = tmp / "e.json", script = tmp / "script.json";
    int64_t layer = 0, index = 0, step = 0;
    int task = 0;
    StepFixture() {
        auto r = test::run_interp("project -q " + quote(policy) + " --out " + quote(cache.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        r = test::run_interp("match -q --cache " + quote(cache.string()) + " --model " + quote(policy) + " --concept motion --k 2 --out " +
                             quote(cand.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        r = test::run_interp("evidence -q --policy " + quote(policy) + " --candidates " + quote(cand.string()) +
                             " --suite goal --task 1 --seeds 0 --out " + quote(evidence.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        const json c = interp::json_read_file(cand.string()), e = interp::json_read_file(evidence.string());
        layer = c["neurons"][0]["layer"], index = c["neurons"][0]["index"];
        for (const auto& n : e["neurons"])
            if (n["layer"] == layer && n["index"] == index) step = n["top_steps"][0]["step"];
        task = e["episodes"][0]["task"];
        const std::string name = "L" + std::to_string(layer) + ":" + std::to_string(index);
        test::write_file(script, "[{\"select\": \"" + name + R"("}, {"wait": 2}, {"click": "Evidence"}, {"wait": 2},
            {"click": "open top step 1"}, {"wait": 2}, {"click": "Alpha"}, {"type": "7.5"}, {"key": "Enter"},
            {"click": "Set selected"}, {"wait": 2}])");
    }
    std::string options() const {
        return "--session " + quote((tmp / "s.json").string()) + " --evidence " + quote(evidence.string()) + " --policy " + quote(policy);
    }
};

}  // namespace

TEST_CASE("ui headless: the Evidence tab opens a neuron's top step in the Step view — setting the neuron there moves its word as the probe says") {
    StepFixture f;
    const auto shot = f.tmp / "shot.png";
    auto r = test::run_interp("ui --model " + quote(f.policy) + " --cache " + quote(f.cache.string()) + " --candidates " +
                              quote(f.cand.string()) + " " + f.options() + " --headless --script " + quote(f.script.string()) +
                              " --screenshot " + quote(shot.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    int w = 0, h = 0;
    CHECK(test::png_pixel_variance(shot.string(), w, h) > 100.0);

    // What the status line said against the probe asked the same in this process.
    interp::ui::StepProbe probe(f.policy, interp::sim::Suite::named("goal"), f.policy, interp::model::Checkpoint(f.policy).fingerprint());
    probe.run(f.task, 0);
    const auto as_run = probe.outcome(f.step, {}), set = probe.outcome(f.step, {{{f.layer, f.index}, 7.5f}});
    const auto& words = probe.slot_words(0);
    const size_t said = std::find(words.begin(), words.end(), as_run.words[0]) - words.begin();
    char change[200];
    std::snprintf(change, sizeof change, "p(%s) %.3f -> %.3f; command z %+.1f -> %+.1f mm", probe.word_label(words[said]).c_str(),
                  as_run.probabilities[0][said], set.probabilities[0][said], as_run.action.dz * 1e3, set.action.dz * 1e3);
    CAPTURE(r.out);
    CHECK(r.out.find("ui: step " + std::to_string(f.step) + ": " + as_run.said + "\n") != std::string::npos);
    CHECK(r.out.find("with 1 neuron set: " + set.said + " (z: " + change + ")") != std::string::npos);
    CHECK(set.probabilities[0] != as_run.probabilities[0]);
}

TEST_CASE("ui headless: an OpenVLA checkpoint's Step view runs an episode, opens a step after LIBERO's waits and switches off the neuron that wrote x, as the probe says") {
    test::TempDir tmp;
    const std::string model = test::synth_openvla(tmp.path()), cache = (tmp / "p.safetensors").string();
    auto r = test::run_interp("project -q " + quote(model) + " --out " + quote(cache));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string suite = test::short_goal_suite(tmp.path(), 24);

    // The neuron that wrote step 12's x token most, by the probe in this process.
    interp::ui::StepProbe probe(model, interp::sim::Suite::load(suite), model, interp::model::Checkpoint(model).fingerprint(), {}, 2);
    probe.run(0, 0);
    const auto as_run = probe.outcome(12, {});
    interp::AttributionParams params;
    params.top = 8, params.ablate = 0;
    const interp::model::NeuronId top = probe.attribute(as_run, 0, {}, params).promoters.at(0).id;
    const std::string name = "L" + std::to_string(top.layer) + ":" + std::to_string(top.index);
    const auto off = probe.outcome(12, {{top, 0}});

    const auto script = tmp / "script.json", shot = tmp / "shot.png";
    test::write_file(script, R"([{"wait": 2}, {"click": "Step view"}, {"wait": 2}, {"click": "Run episode"}, {"wait": 2}, {"click": "Step"},
        {"type": "12"}, {"key": "Enter"}, {"wait": 2}, {"click": "off )" + name + R"("}, {"wait": 2}])");
    r = test::run_interp("ui --model " + quote(model) + " --cache " + quote(cache) + " --session " + quote((tmp / "s.json").string()) +
                         " --policy " + quote(model) + " --suite-file " + quote(suite) + " --threads 2 --headless --script " +
                         quote(script.string()) + " --screenshot " + quote(shot.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CAPTURE(r.out);
    int w = 0, h = 0;
    CHECK(test::png_pixel_variance(shot.string(), w, h) > 100.0);
    CHECK(r.out.find("ui: step 12: " + as_run.said + "\n") != std::string::npos);
    const size_t said = static_cast<size_t>(as_run.words[0]);  // x's words are every logit row
    char change[200];
    std::snprintf(change, sizeof change, "p(%s) %.3f -> %.3f; command z %+.1f -> %+.1f mm", probe.word_label(as_run.words[0]).c_str(),
                  as_run.probabilities[0][said], off.probabilities[0][said], as_run.action.dz * 1e3, off.action.dz * 1e3);
    CHECK(r.out.find("with 1 neuron set: " + off.said + " (x: " + change + ")") != std::string::npos);
    CHECK(off.probabilities[0][said] < as_run.probabilities[0][said]);  // its top promoter gone, x's token is less likely
}

TEST_CASE("ui headless: an OpenVLA neuron's top step opens from the Evidence tab after its episode ran only to that step") {
    test::TempDir tmp;
    const std::string model = test::synth_openvla(tmp.path()), cache = (tmp / "p.safetensors").string(), cand = (tmp / "cand.json").string(),
                      evidence = (tmp / "e.json").string();
    const std::string suite = test::short_goal_suite(tmp.path(), 24);
    for (const std::string& c : {"project -q " + quote(model) + " --out " + quote(cache),
                                 "match -q --cache " + quote(cache) + " --model " + quote(model) + " --concept motion --k 2 --out " + quote(cand),
                                 "evidence -q --policy " + quote(model) + " --candidates " + quote(cand) + " --suite-file " + quote(suite) +
                                     " --task 0 --seeds 0 --out " + quote(evidence)}) {
        const auto r = test::run_interp(c);
        REQUIRE_MESSAGE(r.status == 0, r.err);
    }
    const json c = interp::json_read_file(cand), e = interp::json_read_file(evidence);
    CHECK(e["suite_file"] == suite);  // so that the report's frames run the same episodes
    const int64_t layer = c["neurons"][0]["layer"], index = c["neurons"][0]["index"];
    int64_t step = -1;
    for (const auto& n : e["neurons"])
        if (n["layer"] == layer && n["index"] == index) step = n["top_steps"][0]["step"];
    REQUIRE(step >= 10);  // OpenVLA's evidence starts after LIBERO's wait steps
    const std::string name = "L" + std::to_string(layer) + ":" + std::to_string(index);
    const auto script = tmp / "script.json";
    test::write_file(script, "[{\"select\": \"" + name + R"("}, {"wait": 2}, {"click": "Evidence"}, {"wait": 2},
        {"click": "open top step 1"}, {"wait": 2}])");
    const auto r = test::run_interp("ui --model " + quote(model) + " --cache " + quote(cache) + " --candidates " + quote(cand) + " --session " +
                                    quote((tmp / "s.json").string()) + " --evidence " + quote(evidence) + " --policy " + quote(model) +
                                    " --threads 2 --headless --script " + quote(script.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);  // no --suite: the step view acts in the evidence's suite file
    CAPTURE(r.out);
    CAPTURE(r.err);
    // What the policy said there, as the evidence recorded it; the episode ran to that step and stopped.
    std::string said;
    for (const auto& n : e["neurons"])
        if (n["layer"] == layer && n["index"] == index)
            for (const auto& w : n["top_steps"][0]["phrase"]) said += (said.empty() ? "" : " ") + w.get<std::string>();
    CHECK(r.out.find("ui: step " + std::to_string(step) + ": " + said + "\n") != std::string::npos);
    const std::string ran = std::to_string(step + 1) + "/" + std::to_string(step + 1) + " steps";
    CHECK(r.err.find(ran) != std::string::npos);

    // In another suite than the evidence's, its top steps do not open: the script's button is not there.
    const auto other = test::run_interp("ui --model " + quote(model) + " --cache " + quote(cache) + " --candidates " + quote(cand) +
                                        " --session " + quote((tmp / "s.json").string()) + " --evidence " + quote(evidence) + " --policy " +
                                        quote(model) + " --suite goal --threads 2 --headless --script " + quote(script.string()));
    CHECK(other.status == 1);
    CHECK(other.err.find("open top step 1") != std::string::npos);
}

TEST_CASE("ui: evidence or a policy made with another model, and a policy that is no folder, are one line — exit 1") {
    Workbench w;
    const std::string policy = test::tiny_policy(), evidence = (w.dir / "e.json").string(), set = (w.dir / "tiny-set.json").string();
    test::write_neuron_set(set, policy, {{0, 3}});
    auto r = test::run_interp("evidence -q --policy " + quote(policy) + " --set " + quote(set) + " --suite goal --task 1 --seeds 0 --out " +
                              quote(evidence));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = w.headless("[]", "--evidence " + quote(evidence));
    CHECK(r.status == 1);
    CHECK(r.err.find(evidence + ": made with another model") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    r = w.headless("[]", "--policy " + quote(policy));
    CHECK(r.status == 1);
    CHECK(r.err.find(policy + ": its language model is not " + w.model.string()) != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    r = w.headless("[]", "--policy " + quote((w.dir / "nowhere").string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("nowhere") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    r = w.headless("[]", "--policy " + quote(policy) + " --suite no-such-suite");
    CHECK(r.status == 1);
    CHECK(r.err.find("unknown suite 'no-such-suite' (spatial, object, goal, long; or --suite-file FILE)") != std::string::npos);
    CHECK(test::line_count(r.err) == 1);
    CHECK_FALSE(test::fs::exists(w.shot));
}

TEST_CASE("ui window: starts in a GLFW window under Xvfb and its framebuffer is not blank") {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) return test::skip("xvfb-run is not installed (apt-get install xvfb)");
    Workbench w;
    const auto out = w.dir / "window.png";
    auto r = test::run("INTERP=" + quote(INTERP_BINARY) + " " + quote(INTERP_TESTS_DIR "/../scripts/ui-window-check.sh") + " " +
                       quote(w.model.string()) + " " + quote(w.cache.string()) + " " + quote(w.candidates.string()) + " " +
                       quote(out.string()) + " 1000x640");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    int width = 0, height = 0;
    CHECK(test::png_pixel_variance(out.string(), width, height) > 100.0);
    CHECK(width == 1000);
    CHECK(height == 640);
}

TEST_CASE("ui window: keys pressed and released between two frames act once under Xvfb — keep, export, quit by xdotool") {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) return test::skip("xvfb-run is not installed (apt-get install xvfb)");
    if (std::system("command -v xdotool >/dev/null 2>&1") != 0) return test::skip("xdotool is not installed (apt-get install xdotool)");
    Workbench w;
    const auto script = w.dir / "select.json";
    test::write_file(script, R"([{"select": "L4:10"}, {"wait": 2}])");
    auto r = test::run("bash " + quote(INTERP_TESTS_DIR "/ui/window-keys.sh") + " " + quote(INTERP_BINARY) + " " +
                       quote(w.model.string()) + " " + quote(w.cache.string()) + " " + quote(w.candidates.string()) + " " +
                       quote(w.session.string()) + " " + quote(w.set.string()) + " " + quote(script.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);  // 4: Ctrl+Q was lost and the window did not quit
    const json session = interp::json_read_file(w.session.string());
    CHECK(decided(session["decisions"]) == std::vector<std::tuple<int, int, std::string, std::string>>{{4, 10, "keep", ""}});
    CHECK(session["unexported_changes"] == false);
    REQUIRE(test::fs::exists(w.set));
    const json set = interp::json_read_file(w.set.string());
    CHECK(decided(set["manual_decisions"]) == std::vector<std::tuple<int, int, std::string, std::string>>{{4, 10, "keep", ""}});
}

TEST_CASE("ui window: the Step view draws its scene frame and steered phrase in a GLFW window under Xvfb — the pixels the headless run draws") {
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) return test::skip("xvfb-run is not installed (apt-get install xvfb)");
    StepFixture f;
    const auto window = f.tmp / "window.png", headless = f.tmp / "headless.png";
    auto r = test::run("INTERP=" + quote(INTERP_BINARY) + " " + quote(INTERP_TESTS_DIR "/../scripts/ui-window-check.sh") + " " +
                       quote(f.policy) + " " + quote(f.cache.string()) + " " + quote(f.cand.string()) + " " + quote(window.string()) +
                       " 1100x700 " + quote(f.script.string()) + " " + f.options());
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("with 1 neuron set: ") != std::string::npos);
    r = test::run_interp("ui --model " + quote(f.policy) + " --cache " + quote(f.cache.string()) + " --candidates " + quote(f.cand.string()) +
                         " " + f.options() + " --headless --size 1100x700 --frames 30 --script " + quote(f.script.string()) +
                         " --screenshot " + quote(headless.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    // The window's OpenGL 3 renderer and the headless OpenGL 2 one draw the same frame texture,
    // bars and text: the scene camera's OSMesa context did not disturb the window's.
    int w = 0, h = 0, n = 0, hw = 0, hh = 0;
    CHECK(test::png_pixel_variance(window.string(), w, h) > 100.0);
    unsigned char* a = stbi_load(window.c_str(), &w, &h, &n, 3);
    unsigned char* b = stbi_load(headless.c_str(), &hw, &hh, &n, 3);
    REQUIRE(a != nullptr);
    REQUIRE(b != nullptr);
    REQUIRE(w == hw);
    REQUIRE(h == hh);
    double differ = 0;  // share of pixel channels more than 8 levels apart
    for (size_t i = 0; i < static_cast<size_t>(w) * h * 3; ++i) differ += std::abs(int(a[i]) - int(b[i])) > 8;
    stbi_image_free(a);
    stbi_image_free(b);
    CHECK(differ / (static_cast<double>(w) * h * 3) < 0.001);  // identical on Mesa's llvmpipe here
}
