// interp eval through the binary: a steered evaluation of the committed policy writes
// interp.eval/1 with the summary fields per suite and task, which `interp report` renders; bad
// input (a set for another model or with neurons the model lacks, an unknown concept or
// controller, training seeds) is one error line, exit 1, and leaves no output file.
#include <doctest/doctest.h>

#include <filesystem>
#include <limits>

#include <nlohmann/json.hpp>

#include "helpers.h"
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
    REQUIRE(j["summary"].size() == 1);
    const nlohmann::json& s = j["summary"][0];
    CHECK(s["method"] == "C=5");
    for (const char* key : {"success_rate", "height_mean", "height_p95", "aat", "speed_mean", "sat"}) {
        CAPTURE(key);
        CHECK(s[key].is_number());
        CHECK(s["tasks"][0][key].is_number());
    }
    REQUIRE(j["episodes"].size() == 2);
    const nlohmann::json& e = j["episodes"][0];
    CHECK(e["trace"]["height_m"].size() == e["steps"].get<size_t>() - 20);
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
    } cases[] = {
        {" --set " + quote(other) + " --concept height", "other.json"},
        {" --set " + quote(missing) + " --concept height", "missing.json"},
        {" --set " + quote(set) + " --concept width", "'width' is not a concept"},
        {" --set " + quote(set) + " --concept height --controller lqr", "'lqr' is not a controller"},
        {" --set " + quote(set) + " --concept height --controller static:x", "static:C needs a number"},
        {" --set " + quote(set) + " --concept height --seeds 998-1001", "training seeds"},
    };
    for (const auto& c : cases) {
        CAPTURE(c.args);
        const bool seeds = c.args.find("--seeds") != std::string::npos;
        const test::RunResult r = run_interp(base + c.args + (seeds ? "" : " --seeds 0"));
        CHECK(r.status == 1);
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
    const std::string height = test::read_file(tmp / "paper" / "height-spatial.json");
    const nlohmann::json j = nlohmann::json::parse(height);
    CHECK(j["concept"] == "height");
    std::vector<std::string> methods;
    for (const auto& row : j["summary"]) methods.push_back(row["method"]);
    CHECK(methods == std::vector<std::string>{"unsteered", "C=5", "C=10", "C=20", "CTRL-STEER(PID)", "CTRL-STEER(RL)"});
    CHECK(std::filesystem::exists(tmp / "paper" / "rl" / "spatial-height-all.json"));
    CHECK(nlohmann::json::parse(test::read_file(tmp / "paper" / "speed-spatial.json"))["concept"] == "speed");

    // An interrupted job: the PID part and the final files gone; the rerun makes the same bytes.
    std::filesystem::remove(tmp / "paper" / "parts" / "spatial-height-pid.json");
    std::filesystem::remove(tmp / "paper" / "height-spatial.json");
    r = run_interp(args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::read_file(tmp / "paper" / "height-spatial.json") == height);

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
    CHECK(j["summary"][0]["method"] == "CTRL-STEER(PID) + C=3");
    const nlohmann::json& e = j["episodes"][0];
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
