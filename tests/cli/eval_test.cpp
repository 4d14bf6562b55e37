// interp eval through the binary: a steered evaluation of the committed policy writes
// interp.eval/1 with the summary fields per suite and task, which `interp report` renders; bad
// input (a set for another model or with neurons the model lacks, an unknown concept or
// controller, training seeds) is one error line, exit 1, and leaves no output file.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "src/model/checkpoint.h"
#include "vla/policy-fixture.h"

using test::quote;
using test::run_interp;

namespace {

const std::string kModel = INTERP_TESTS_DIR "/../models/minivla";

}  // namespace

TEST_CASE("cli.eval: a static run writes the summary per suite and task and every episode's traces, and report renders it "
          "(and refuses it damaged)") {
    test::TempDir tmp;
    const std::string set = (tmp / "set.json").string(), out = (tmp / "eval.json").string();
    test::write_neuron_set(set, kModel, {{1, 10}, {2, 300}, {3, 77}});
    auto r = run_interp("eval --policy " + quote(kModel) + " --set " + quote(set) +
                        " --concept height --controller static:5 --suite goal --task 1 --seeds 0-1 -q --out " + quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("C=5") != std::string::npos);
    const nlohmann::json j = nlohmann::json::parse(test::read_file(out));
    CHECK(j["schema"] == "interp.eval/1");
    CHECK(j["concept"] == "height");
    REQUIRE(j["summary"].size() == 2);  // the unsteered baseline, then the method
    CHECK(j["summary"][0]["method"] == "unsteered");
    CHECK_FALSE(j["summary"][0].contains("vs_unsteered"));
    const nlohmann::json& s = j["summary"][1];
    CHECK(s["method"] == "C=5");
    for (const char* key : {"success_rate", "height_mean", "height_p95", "aat", "speed_mean", "sat", "move_x_mm", "hook_z_mm"}) {
        CAPTURE(key);
        CHECK(s[key].is_number());
        CHECK(s[std::string(key) + "_ci"].size() == 2);
        CHECK(s[std::string(key) + "_ci"][0] <= s[key]);
        CHECK(s[key] <= s[std::string(key) + "_ci"][1]);
        CHECK(s["tasks"][0][key].is_number());
        CHECK(s["vs_unsteered"][key].is_number());
    }
    CHECK(s["vs_unsteered"]["pairs"] == 2);
    CHECK(j["bootstrap"]["resamples"] == 2000);
    REQUIRE(j["episodes"].size() == 4);
    const nlohmann::json& e = j["episodes"][2];
    CHECK(e["method"] == "C=5");
    const size_t steps = e["steps"].get<size_t>() - 20;
    CHECK(e["trace"]["height_m"].size() == steps);
    CHECK(e["trace"]["position_m"].size() == steps);
    CHECK(e["trace"]["command_m"].size() == steps);
    CHECK(e["trace"]["hook_effect_m"].size() == steps);  // steered at every step
    CHECK(j["episodes"][0]["trace"]["hook_effect_m"].empty());  // unsteered: the hook never acts
    CHECK(e["trace"]["alpha"][0] == 5.0);
    CHECK(!e.contains("timing_s"));

    r = run_interp("report --model " + quote(kModel) + " --set " + quote(set) + " --eval " + quote(out) + " --out " +
                   quote((tmp / "report").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::read_file(tmp / "report" / "index.html").find("C=5") != std::string::npos);

    // The same file with one trace value damaged to -2^63 (as fuzzing the demo's eval-pid.json
    // made it, where PLplot was left spinning on an empty window): one line and exit 1, at once.
    nlohmann::ordered_json damaged = nlohmann::ordered_json::parse(test::read_file(out));
    damaged["episodes"][1]["trace"]["height_m"][7] = std::numeric_limits<int64_t>::min();
    const std::string bad = (tmp / "damaged.json").string();
    test::write_file(bad, damaged.dump());
    r = run_interp("report --model " + quote(kModel) + " --set " + quote(set) + " --eval " + quote(bad) + " --out " +
                   quote((tmp / "report2").string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + bad + ": episodes[1].trace.height_m[7]: expected a finite number in [-100, 100], got -9223372036854775808\n");
    CHECK_FALSE(std::filesystem::exists(tmp / "report2"));
}

TEST_CASE("cli.eval: bad input is one line naming the thing, exit 1, and no output file") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), other = (tmp / "other.json").string(),
                      missing = (tmp / "missing.json").string(), out = (tmp / "eval.json").string();
    test::write_neuron_set(set, policy, {{0, 1}, {1, 2}});
    test::write_neuron_set(other, policy, {{0, 1}}, "xxh3:0");
    test::write_neuron_set(missing, policy, {{0, 1}, {99, 2}});
    const std::string base = "eval -q --policy " + quote(policy) + " --suite goal --task 0 --out " + quote(out);
    const struct {
        std::string args, says;
        int status;  // 1 bad input, 2 a value that names nothing (bad usage)
    } cases[] = {
        {" --set " + quote(other) + " --concept height", "other.json", 1},
        {" --set " + quote(missing) + " --concept height", "missing.json", 1},
        {" --set " + quote(set) + " --concept width", "'width' is not a concept", 2},
        {" --set " + quote(set) + " --concept height --controller lqr", "'lqr' is not a controller", 2},
        {" --set " + quote(set) + " --concept height --controller static:x", "static:C needs a number", 2},
        {" --set " + quote(set) + " --concept height --seeds 998-1001", "training seeds", 1},
    };
    for (const auto& c : cases) {
        CAPTURE(c.args);
        const bool seeds = c.args.find("--seeds") != std::string::npos;
        const test::RunResult r = run_interp(base + c.args + (seeds ? "" : " --seeds 0"));
        CHECK(r.status == c.status);
        CHECK(test::line_count(r.err) == 1);
        CHECK(r.err.find(c.says) != std::string::npos);
        CHECK_FALSE(std::filesystem::exists(out));
    }
}

TEST_CASE("cli.eval: --paper-table writes one file per concept with every method, and resumes from its parts to the same bytes") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), out = (tmp / "paper").string();
    test::write_neuron_set(set, policy, {{0, 3}, {1, 5}});
    const std::string args = "eval --paper-table -q --policy " + quote(policy) + " --set " + quote(set) +
                             " --suite spatial --seeds 0 --threads 2 --rl-per-suite --rl-iterations 1 --rl-episodes 2"
                             " --rl-warm-episodes 2 --out " + quote(out);
    auto r = run_interp(args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("CTRL-STEER Table 2") != std::string::npos);
    CHECK(r.out.find("CTRL-STEER Table 3") != std::string::npos);
    const std::string height = test::content_of(tmp / "paper" / "height-spatial.json");
    const nlohmann::json j = nlohmann::json::parse(test::read_file(tmp / "paper" / "height-spatial.json"));
    CHECK(j["concept"] == "height");
    std::vector<std::string> methods;
    for (const auto& row : j["summary"]) methods.push_back(row["method"]);
    CHECK(methods == std::vector<std::string>{"unsteered", "C=5", "C=10", "C=20", "CTRL-STEER(PID)", "CTRL-STEER(RL)"});
    CHECK(std::filesystem::exists(tmp / "paper" / "rl" / "spatial-height-all.json"));
    CHECK(nlohmann::json::parse(test::read_file(tmp / "paper" / "speed-spatial.json"))["concept"] == "speed");
    // Each method's controller is recorded (the RL one by its file), so that its episodes run again the same.
    CHECK(j["methods"].size() == 6);
    CHECK(j["methods"][5]["controllers"][0]["files"][0]["task"] == "all");
    r = run_interp("reproduce -q --episodes 12 " + quote((tmp / "paper" / "height-spatial.json").string()));
    CHECK_MESSAGE(r.status == 0, r.out);
    // The speed file holds the unsteered and static rows it shares with the height file, run for height.
    r = run_interp("reproduce -q " + quote((tmp / "paper" / "speed-spatial.json").string()));
    CHECK_MESSAGE(r.status == 0, r.out);

    // A rerun with other settings refuses the parts they would have changed, naming the setting.
    r = run_interp(args + " --lambda 1000");
    CHECK(r.status == 1);
    CHECK(r.err.find("spatial-height-rl.json: made with other CTRL-STEER(RL) settings (settings.lambda: 500.0 recorded, 1000.0 now)") !=
          std::string::npos);
    r = run_interp(args + " --kp 8");
    CHECK(r.status == 1);
    CHECK(r.err.find("spatial-height-pid.json: made with other CTRL-STEER(PID) settings (settings.pid.kp: 4.0 recorded, 8.0 now)") !=
          std::string::npos);
    CHECK(test::interp_lines(r.err) == 1);

    // An interrupted job: the PID part and the final files gone; the rerun makes the same bytes.
    std::filesystem::remove(tmp / "paper" / "parts" / "spatial-height-pid.json");
    std::filesystem::remove(tmp / "paper" / "height-spatial.json");
    r = run_interp(args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::content_of(tmp / "paper" / "height-spatial.json") == height);

    // Parts made with other seeds are not mixed in.
    r = run_interp("eval --paper-table -q --policy " + quote(policy) + " --set " + quote(set) +
                   " --suite spatial --seeds 1 --rl-per-suite --out " + quote(out));
    CHECK(r.status == 1);
    CHECK(r.err.find("another policy, neuron set or seeds") != std::string::npos);
}

TEST_CASE("cli.train-rl: writes a controller and its curve, and eval refuses it for another set, concept or task") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), other = (tmp / "other.json").string(),
                      rl = (tmp / "rl.json").string(), out = (tmp / "eval.json").string();
    test::write_neuron_set(set, policy, {{0, 1}, {1, 2}});
    test::write_neuron_set(other, policy, {{0, 1}, {1, 3}});
    auto r = run_interp("train-rl -q --policy " + quote(policy) + " --set " + quote(set) +
                        " --concept height --suite goal --task 0 --iterations 1 --episodes 2 --warm-episodes 2 --out " + quote(rl));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json curve = nlohmann::json::parse(test::read_file(tmp / "rl.curve.json"));
    CHECK(curve["iterations"].size() == 2);
    CHECK(curve["meta"]["concept"] == "height");
    // The report plots the curve; a damaged one is one line naming the file and the field.
    const std::string report = "report --model " + quote(policy) + " --set " + quote(set) + " --out " + quote((tmp / "report").string());
    r = run_interp(report + " --rl-curve " + quote((tmp / "rl.curve.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(std::filesystem::exists(tmp / "report" / "rl1-return.png"));
    CHECK(std::filesystem::exists(tmp / "report" / "rl1-concept.png"));
    CHECK(test::read_file(tmp / "report" / "index.html").find("RL training · height on goal") != std::string::npos);
    nlohmann::json damaged = curve;
    damaged["iterations"][1]["success_rate"] = 7;
    test::write_file(tmp / "damaged.curve.json", damaged.dump());
    r = run_interp(report + " --rl-curve " + quote((tmp / "damaged.curve.json").string()));
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK_MESSAGE(r.err.find("damaged.curve.json: iterations[1].success_rate: expected") != std::string::npos, r.err);

    const std::string base = "eval -q --policy " + quote(policy) + " --suite goal --seeds 0 --controller rl:" + quote(rl) + " --out " + quote(out);
    r = run_interp(base + " --set " + quote(set) + " --concept height --task 0");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("CTRL-STEER(RL)") != std::string::npos);
    std::filesystem::remove(out);
    const struct {
        std::string args, says;
    } cases[] = {
        {" --set " + quote(other) + " --concept height --task 0", "another neuron set"},
        {" --set " + quote(set) + " --concept speed --task 0", "not speed"},
        {" --set " + quote(set) + " --concept height --task 1", "trained on task"},
    };
    for (const auto& c : cases) {
        CAPTURE(c.args);
        r = run_interp(base + c.args);
        CHECK(r.status == 1);
        CHECK(test::line_count(r.err) == 1);
        CHECK(r.err.find(c.says) != std::string::npos);
        CHECK_FALSE(std::filesystem::exists(out));
    }
}

TEST_CASE("cli.eval: two concepts steer two sets at once, each with its controller") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), up = (tmp / "up.json").string(), fast = (tmp / "fast.json").string(),
                      out = (tmp / "eval.json").string();
    test::write_neuron_set(up, policy, {{0, 1}, {1, 2}});
    test::write_neuron_set(fast, policy, {{1, 7}});
    auto r = run_interp("eval -q --policy " + quote(policy) + " --suite goal --task 0 --seeds 0-1 --set " + quote(up) +
                        " --concept height --controller pid --set " + quote(fast) + " --concept speed --controller static:3 --out " +
                        quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json j = nlohmann::json::parse(test::read_file(out));
    CHECK(j["concepts"] == nlohmann::json{"height", "speed"});
    CHECK(j["summary"][0]["method"] == "unsteered");
    CHECK(j["summary"][1]["method"] == "CTRL-STEER(PID) + C=3");
    CHECK(j["summary"][1]["vs_unsteered"]["pairs"] == 2);
    const nlohmann::json& e = j["episodes"][2];
    CHECK(e["channels"][1]["target"] == 30.0);
    CHECK(e["trace"]["alpha_neurons"][0].size() == 3);
    CHECK(e["trace"]["alpha_neurons"][0][2] == 3.0);  // the speed set's neuron, after the height set's two

    r = run_interp("eval -q --policy " + quote(policy) + " --suite goal --task 0 --seeds 0 --set " + quote(up) +
                   " --concept height --controller none --set " + quote(fast) + " --concept speed --controller pid");
    CHECK(r.status == 2);
    CHECK(r.err.find("'none' steers nothing") != std::string::npos);
}

TEST_CASE("cli.eval: --suite-file runs a suite file as --suite runs the shipped one, to the same episodes") {
    test::TempDir tmp;
    const std::string set = (tmp / "set.json").string();
    test::write_neuron_set(set, kModel, {{1, 10}, {2, 300}});
    const std::string common = "eval --policy " + quote(kModel) + " --set " + quote(set) + " --concept height --controller static:5 "
                               "--task 1 --seeds 0 -q --out ";
    const std::string named = (tmp / "named.json").string(), file = (tmp / "file.json").string();
    auto r = run_interp(common + quote(named) + " --suite goal");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp(common + quote(file) + " --suite-file " + quote(INTERP_TESTS_DIR "/../src/sim/suites/goal.json"));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json a = nlohmann::json::parse(test::read_file(named)), b = nlohmann::json::parse(test::read_file(file));
    CHECK(a["episodes"] == b["episodes"]);
    CHECK(a["summary"] == b["summary"]);
    r = run_interp(common + quote(file) + " --suite goal --suite-file x.json");
    CHECK(r.status == 2);  // one or the other
}

TEST_CASE("cli.eval: --sweep and --controls run every alpha for the set and for random sets of its layers, in one file") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), out = (tmp / "eval.json").string();
    test::write_neuron_set(set, policy, {{0, 1}, {0, 9}, {1, 2}});
    const std::string args = "eval -q --policy " + quote(policy) + " --set " + quote(set) +
                             " --concept height --controller static --sweep alpha=0,5 --controls 2 --controls-seed 9"
                             " --suite goal --task 0 --seeds 0-1 --out ";
    auto r = run_interp(args + quote(out) + " --threads 2");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("random sets") != std::string::npos);
    const nlohmann::json j = nlohmann::json::parse(test::read_file(out));
    REQUIRE(j["controls"]["sets"].size() == 2);
    CHECK(j["controls"]["seed"] == 9);
    const std::set<std::pair<int, int>> members = {{0, 1}, {0, 9}, {1, 2}};
    for (const auto& control : j["controls"]["sets"]) {
        REQUIRE(control.size() == 3);
        int layer0 = 0;
        for (const auto& n : control) {
            CHECK_FALSE(members.count({n[0].get<int>(), n[1].get<int>()}));
            layer0 += n[0] == 0;
        }
        CHECK(layer0 == 2);
    }
    // unsteered, then per alpha the set and its two controls
    std::vector<std::pair<std::string, int>> rows;
    for (const auto& row : j["summary"]) rows.push_back({row["method"], row.value("control", -1)});
    CHECK(rows == std::vector<std::pair<std::string, int>>{{"unsteered", -1}, {"C=0", -1}, {"C=0", 0}, {"C=0", 1}, {"C=5", -1}, {"C=5", 0}, {"C=5", 1}});
    CHECK(j["episodes"].size() == 14);
    REQUIRE(j["null"].is_array());
    int seen = 0;
    for (const auto& c : j["null"]) {
        if (c["metric"] != "height_mean") continue;
        ++seen;
        CHECK(c["paired"] == true);
        CHECK(c["null_effects"].size() == 2);
        CHECK(c["rank"] >= 1);
        CHECK(c["rank"] <= 3);
        CHECK(c["p_upper"] >= 1.0 / 3 - 1e-12);
    }
    CHECK(seen == 2);  // C=0 and C=5
    // The report draws the dose-response and the set against its controls.
    r = run_interp("report --model " + quote(policy) + " --set " + quote(set) + " --eval " + quote(out) + " --out " +
                   quote((tmp / "report").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string html = test::read_file(tmp / "report" / "index.html");
    CHECK(html.find("Dose-response: Δ Height (m) vs unsteered") != std::string::npos);
    CHECK(html.find("random sets of its size and layers (grey)") != std::string::npos);
    CHECK(std::filesystem::exists(tmp / "report" / "steer1-dose-height_mean.png"));
    CHECK(std::filesystem::exists(tmp / "report" / "steer1-controls.png"));
    // The same bytes on one thread.
    const std::string one = (tmp / "one.json").string();
    r = run_interp(args + quote(one) + " --threads 1");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::content_of(one) == test::content_of(out));

    struct Case {
        std::string args, says;
    };
    const std::vector<Case> cases = {
        {"--controller static:5 --sweep alpha=0,5", "--sweep: sweeps the static controller's alpha"},
        {"--controller static", "static needs its alpha"},
        {"--controller static --sweep alpha=1,x", "--sweep: 'x' is not a number"},
        {"--controller static --sweep beta=1", "give the coefficients to sweep"},
        {"--controller none --controls 2", "--controls: compares steered sets"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.args);
        r = run_interp("eval -q --policy " + quote(policy) + " --set " + quote(set) + " --concept height --suite goal --task 0 --seeds 0 " +
                       c.args + " --out " + quote((tmp / "bad.json").string()));
        CHECK(r.status == 2);
        CHECK(test::line_count(r.err) == 1);
        CHECK_MESSAGE(r.err.find(c.says) != std::string::npos, r.err);
        CHECK_FALSE(std::filesystem::exists(tmp / "bad.json"));
    }
}

namespace {

// minivla with one neuron planted to push "forward": its down_proj column made the direction in
// which the final norm and lm_head raise the logit of "forward" over "backward" (and nothing
// else). Steered, the policy's x slot moves towards "forward", which the grammar reads as +x.
void plant_forward(const std::filesystem::path& dir, int64_t layer, int64_t neuron) {
    std::filesystem::copy(kModel, dir);
    std::vector<float> direction;
    {
        const interp::model::Checkpoint ck(dir.string());
        const int64_t d = ck.config().d_model;
        const auto forward = ck.tokenizer().find_word("forward"), backward = ck.tokenizer().find_word("backward");
        REQUIRE(forward);
        REQUIRE(backward);
        std::vector<float> f(d), b(d), g(d);
        ck.lm_head().row_to_f32(*forward, f.data());
        ck.lm_head().row_to_f32(*backward, b.data());
        ck.final_norm().row_to_f32(0, g.data());
        double norm = 0;
        for (int64_t i = 0; i < d; ++i) direction.push_back((f[i] - b[i]) * g[i]), norm += direction.back() * direction.back();
        for (float& x : direction) x = static_cast<float>(x / std::sqrt(norm));
    }
    const std::filesystem::path file = dir / "model.safetensors";
    std::string bytes = test::read_file(file);
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);
    const nlohmann::json header = nlohmann::json::parse(bytes.substr(8, n));
    const nlohmann::json& t = header.at("model.layers." + std::to_string(layer) + ".mlp.down_proj.weight");
    REQUIRE(t["dtype"] == "F32");
    const int64_t rows = t["shape"][0], cols = t["shape"][1];
    REQUIRE(rows == static_cast<int64_t>(direction.size()));
    const size_t base = 8 + n + t["data_offsets"][0].get<size_t>();
    for (int64_t r = 0; r < rows; ++r) {
        const float v = 0.5f * direction[r];
        std::memcpy(&bytes[base + 4 * (r * cols + neuron)], &v, 4);
    }
    test::write_file(file, bytes);
}

}  // namespace

TEST_CASE("cli.eval: a planted forward neuron's measured direction is +x, and the random sets' is not") {
    test::TempDir tmp;
    const auto policy = tmp / "planted";
    plant_forward(policy, 3, 100);
    const std::string set = (tmp / "set.json").string(), out = (tmp / "eval.json").string();
    test::write_neuron_set(set, policy.string(), {{3, 100}});
    auto r = run_interp("eval -q --policy " + quote(policy.string()) + " --set " + quote(set) +
                        " --concept height --controller static:20 --controls 3 --suite goal --task 0 --seeds 0-3 --out " + quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json j = nlohmann::json::parse(test::read_file(out));
    const nlohmann::json& s = j["summary"][1];
    REQUIRE(s["method"] == "C=20");
    REQUIRE(!s.contains("control"));
    CAPTURE(s.dump());
    CHECK(s["hook_x_mm_ci"][0] > 0.0);  // the interval is above 0
    CHECK(s["hook_x_mm"].get<double>() > std::abs(s["hook_y_mm"].get<double>()));
    CHECK(s["hook_x_mm"].get<double>() > std::abs(s["hook_z_mm"].get<double>()));
    CHECK(s["vs_unsteered"]["move_x_mm"] > 0.0);
    for (const auto& c : j["null"])
        if (c["metric"] == "hook_x_mm") CHECK(c["rank"] == 1);  // above every random set
    CHECK(r.out.find("+x") != std::string::npos);
}

TEST_CASE("cli.tune-pid: a stated search on training seeds writes gains eval steers with, and refuses them elsewhere") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), pid = (tmp / "pid.json").string();
    test::write_neuron_set(set, policy, {{0, 1}, {1, 2}});
    auto r = run_interp("tune-pid -q --policy " + quote(policy) + " --set " + quote(set) +
                        " --concept height --suite goal --task 0 --seeds 1000-1001 --candidates 4 --threads 2 --out " + quote(pid));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json j = nlohmann::json::parse(test::read_file(pid));
    CHECK(j["schema"] == "interp.pid/1");
    const auto& candidates = j["search"]["candidates"];
    REQUIRE(candidates.size() == 4);
    // Candidate 0 is the paper's gains; the best is the highest objective, and the file's gains are its.
    CHECK(candidates[0]["kp"] == 4.0);
    CHECK(candidates[0]["ki"] == 0.5);
    CHECK(candidates[0]["kd"] == 1.0);
    const size_t best = j["search"]["best"];
    for (const auto& c : candidates) {
        CHECK(c["objective"] <= candidates[best]["objective"]);
        CHECK(c["objective"].get<double>() == doctest::Approx(c["success_rate"].get<double>() - c["tracking_error"].get<double>()));
    }
    CHECK(j["gains"]["kp"] == candidates[best]["kp"]);
    CHECK(j["search"]["episodes_per_candidate"] == 2);
    CHECK(r.out.find("best: #") != std::string::npos);
    // A best that never succeeded is said to be one (the tiny policy may or may not succeed here).
    const bool none_succeeded = candidates[best]["success_rate"] == 0.0;
    CHECK((r.err.find("no candidate succeeded in any episode") != std::string::npos) == none_succeeded);

    // The same search, the same bytes on one thread.
    const std::string again = (tmp / "again.json").string();
    r = run_interp("tune-pid -q --policy " + quote(policy) + " --set " + quote(set) +
                   " --concept height --suite goal --task 0 --seeds 1000-1001 --candidates 4 --threads 1 --out " + quote(again));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::content_of(again) == test::content_of(pid));

    const std::string eval = (tmp / "eval.json").string();
    r = run_interp("eval -q --policy " + quote(policy) + " --set " + quote(set) + " --concept height --controller pid:" + quote(pid) +
                   " --suite goal --task 0 --seeds 0 --no-baseline --out " + quote(eval));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(nlohmann::json::parse(test::read_file(eval))["summary"][0]["method"] == "PID (tuned)");

    r = run_interp("tune-pid -q --policy " + quote(policy) + " --set " + quote(set) + " --concept height --suite goal --seeds 0-3 --out " +
                   quote((tmp / "x.json").string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("tune on training seeds") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(tmp / "x.json"));
    struct Case {
        std::string args, says;
    };
    const std::string other = (tmp / "other.json").string();
    test::write_neuron_set(other, policy, {{0, 3}, {1, 2}});
    for (const Case& c : std::vector<Case>{{"--set " + quote(other) + " --concept height --suite goal", "tuned for another neuron set"},
                                           {"--set " + quote(set) + " --concept speed --suite goal", "tuned to steer height, not speed"},
                                           {"--set " + quote(set) + " --concept height --suite spatial", "tuned on the goal suite, not spatial"}}) {
        CAPTURE(c.args);
        r = run_interp("eval -q --policy " + quote(policy) + " " + c.args + " --controller pid:" + quote(pid) + " --seeds 0");
        CHECK(r.status == 1);
        CHECK(test::line_count(r.err) == 1);
        CHECK_MESSAGE(r.err.find(c.says) != std::string::npos, r.err);
    }
}
