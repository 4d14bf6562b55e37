// interp sim --policy DIR through the binary, on a tiny policy folder (tests/vla/policy-fixture.h):
// the JSON names the folder and the hook, --seeds picks any range, the thread count changes
// nothing, a neuron set's hook changes the rollout, --record and --frames work as for the expert,
// and a folder, suite or set that does not fit is one error line (exit 1), misuse exit 2.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/match.h"
#include "interp/neuron-set.h"
#include "src/model/checkpoint.h"
#include "vla/policy-fixture.h"

using test::quote;
using test::run_interp;

namespace {

// A neuron set of every neuron of layer 1 of the model in `model_dir`, for that model, or with
// `fingerprint` when it is given (a set made for another model).
void write_set(const std::string& path, const std::string& model_dir, const std::string& fingerprint = "") {
    std::vector<std::pair<int64_t, int64_t>> neurons;
    for (int64_t i = 0; i < interp::model::Checkpoint(model_dir).config().d_ff; ++i) neurons.emplace_back(1, i);
    test::write_neuron_set(path, model_dir, neurons, fingerprint);
}

}  // namespace

TEST_CASE("cli.sim: --policy DIR runs a learned policy, the JSON names the folder, the seeds and the hook, and --threads changes nothing") {
    const std::string policy = quote(test::tiny_policy());
    auto r = run_interp("sim --suite goal --policy " + policy + " --seeds 3-5 --json");
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["policy"] == "learned");
    CHECK(j["policy_folder"] == test::tiny_policy());
    CHECK(j["fingerprint"].get<std::string>().rfind("xxh3:", 0) == 0);
    CHECK(j["hook"].is_null());
    CHECK(j["seeds"] == nlohmann::json{{"first", 3}, {"last", 5}, {"count", 3}});
    CHECK(j["episodes"] == 30);
    REQUIRE(j["tasks"].size() == 10);
    for (const char* key : {"success_rate", "height_mean", "height_p95", "speed_mean"}) {
        CAPTURE(key);
        CHECK(j[key].is_number());
        CHECK(j["tasks"][0][key].is_number());
    }
    CHECK(j["height_mean"].get<double>() > 0);
    CHECK(j["speed_mean"].get<double>() > 0);

    auto two = run_interp("sim --suite goal --policy " + policy + " --seeds 3-5 --json --threads 2");
    REQUIRE(two.status == 0);
    CHECK(two.out == r.out);

    // One seed of the range alone gives that episode again.
    auto one = run_interp("sim --suite goal --task 0 --policy " + policy + " --seeds 4 --json");
    REQUIRE(one.status == 0);
    auto range = run_interp("sim --suite goal --task 0 --policy " + policy + " --seed 4 --json");
    REQUIRE(range.status == 0);
    CHECK(nlohmann::json::parse(one.out)["tasks"] == nlohmann::json::parse(range.out)["tasks"]);
}

TEST_CASE("cli.sim: --set steers the learned policy with the set's hook, recorded in the JSON") {
    test::TempDir dir;
    const std::string set = (dir / "layer1.json").string();
    write_set(set, test::tiny_policy());
    const std::string base = "sim --suite goal --task 2 --policy " + quote(test::tiny_policy()) + " --seeds 0-1 --json";
    auto plain = run_interp(base);
    auto steered = run_interp(base + " --set " + quote(set) + " --mode replace --alpha 4");
    REQUIRE(plain.status == 0);
    REQUIRE(steered.status == 0);
    const auto p = nlohmann::json::parse(plain.out), s = nlohmann::json::parse(steered.out);
    CHECK(s["hook"] == nlohmann::json{{"set", set}, {"mode", "replace"}, {"alpha", 4.0}, {"neurons", 64}});
    CHECK(s["height_mean"] != p["height_mean"]);
    auto none = run_interp(base + " --set " + quote(set) + " --mode add --alpha 0");
    REQUIRE(none.status == 0);
    CHECK(nlohmann::json::parse(none.out)["tasks"] == p["tasks"]);  // adding 0 changes nothing
}

TEST_CASE("cli.sim: --record and --frames work for a learned policy as for the expert") {
    test::TempDir dir;
    const std::string policy = quote(test::tiny_policy());
    auto r = run_interp("sim --suite goal --task 0 --seed 0 --policy " + policy + " --record " + quote((dir / "d.jsonl").string()));
    REQUIRE(r.status == 0);
    CHECK(test::line_count(test::read_file(dir / "d.jsonl")) == 300);  // the tiny policy never succeeds
    // Episodes side by side record their steps in the same order as one after the other.
    const std::string many = "sim --suite goal --task 1 --seeds 0-2 --policy " + policy + " --record ";
    REQUIRE(run_interp(many + quote((dir / "one.jsonl").string())).status == 0);
    REQUIRE(run_interp(many + quote((dir / "two.jsonl").string()) + " --threads 2").status == 0);
    CHECK(test::line_count(test::read_file(dir / "one.jsonl")) == 900);
    CHECK(test::read_file(dir / "one.jsonl") == test::read_file(dir / "two.jsonl"));
    auto f = run_interp("sim --suite goal --task 0 --seed 0 --policy " + policy + " --frames " + quote((dir / "f").string()) +
                        " --frame-every 100 --size 80x60");
    REQUIRE(f.status == 0);
    CHECK(test::fs::exists(dir / "f" / "contact_sheet.png"));
}

TEST_CASE("cli.sim: a policy folder, suite or neuron set that does not fit is one error line with exit 1") {
    test::TempDir dir;
    auto one_line = [](const test::RunResult& r) { return r.status == 1 && r.out.empty() && test::line_count(r.err) == 1; };

    test::TinyPolicyOptions no_projector;
    no_projector.projector_tensors = false;
    test::tiny_policy_write(dir / "a", no_projector);
    auto a = run_interp("sim --suite goal --policy " + quote((dir / "a").string()));
    CHECK(one_line(a));
    CHECK(a.err == "interp: " + (dir / "a" / "model.safetensors").string() +
                       ": no tensor 'projector.fc1.weight': a policy folder holds its observation projector "
                       "(projector.fc1/fc2) beside the LLaMA tensors\n");

    test::TinyPolicyOptions no_grammar;
    no_grammar.grammar = false;
    test::tiny_policy_write(dir / "b", no_grammar);
    auto b = run_interp("sim --suite goal --policy " + quote((dir / "b").string()));
    CHECK(one_line(b));
    CHECK(b.err.find((dir / "b" / "config.json").string() + ": interp_policy has no \"grammar\"") != std::string::npos);

    test::TinyPolicyOptions goal_only;
    goal_only.suites = {"goal"};
    test::tiny_policy_write(dir / "c", goal_only);
    auto c = run_interp("sim --suite long --policy " + quote((dir / "c").string()));
    CHECK(one_line(c));
    CHECK(c.err.find((dir / "c" / "config.json").string() + ": the observation layout has no object") != std::string::npos);

    const std::string other = (dir / "other.json").string();
    write_set(other, test::tiny_policy(), "xxh3:0");
    auto s = run_interp("sim --suite goal --policy " + quote(test::tiny_policy()) + " --set " + quote(other));
    CHECK(one_line(s));
    CHECK(s.err.rfind("interp: " + other + ": made for another model (fingerprint xxh3:0; ", 0) == 0);
}

TEST_CASE("cli.sim: --set without a learned policy, --alpha without --set, a bad --seeds range or --seeds beside --seed is bad usage (exit 2)") {
    const std::pair<const char*, const char*> cases[] = {
        {"--set s.json", "--set: steers a learned policy: give --policy DIR\n"},
        {"--alpha 5", "--alpha: --mode and --alpha set the hook of a neuron set: give --set S.json\n"},
        {"--seeds 5-2", "--seeds: '5-2' is not A-B (A <= B) or A"},
        {"--seeds 0-4 --seed 2", "--seed excludes --seeds\n"},
        {"--policy /no/such/folder", "--policy: '/no/such/folder' is no folder: give expert, random, a policy folder (models/minivla) or an OpenVLA checkpoint\n"},
    };
    for (const auto& [args, message] : cases) {
        CAPTURE(args);
        const auto r = run_interp(std::string("sim --suite goal ") + args);
        CHECK(r.status == 2);
        CHECK(r.out.empty());
        CHECK(test::usage_message(r.err).rfind(message, 0) == 0);
    }
}
