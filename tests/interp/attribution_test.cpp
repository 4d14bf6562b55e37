// Direct logit attribution (interp/attribution.h): every neuron's contribution is what an
// independent numpy forward pass gives (tests/model/reference_forward.py), on a hand-built case
// of one layer of two neurons, where zeroing a neuron is also computed independently; a planted
// `up` neuron driven by the hook ranks first for `up`; and through the binary, a step past the
// text, an unknown token and a set for another model are one line each.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/attribution.h"
#include "model/planted-up.h"
#include "src/model/ffn-hook.h"
#include "vla/policy-fixture.h"

using namespace interp;
using namespace interp::model;
using json = nlohmann::json;

namespace {

// reference_forward.py on `ids`, attributing `token` at the last position, optionally hooked.
json reference(const test::fs::path& model, const std::vector<int64_t>& ids, int64_t token, const json& hook = nullptr) {
    test::TempDir dir;
    json req = {{"ids", ids}, {"attribute", {{"position", ids.size() - 1}, {"token", token}}}};
    if (!hook.is_null()) req["hook"] = hook;
    test::write_file(dir / "req.json", req.dump());
    const auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/model/reference_forward.py") + " " +
                             test::quote(model.string()) + " " + test::quote((dir / "req.json").string()) + " " +
                             test::quote((dir / "logits.f64").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return json::parse(r.out);
}

// Every neuron listed at both ends, so that all of them can be checked.
AttributionParams everything(const Checkpoint& ck, int64_t ablate) {
    AttributionParams p;
    p.top = ck.config().n_layers * ck.config().d_ff;
    p.ablate = ablate;
    return p;
}

}  // namespace

TEST_CASE("attribution: one layer of two neurons, by hand: contributions and the zeroed logits are numpy's") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layers = 1;
    p.d_ff = 2;
    test::synth(dir / "m", p);
    const Checkpoint ck((dir / "m").string());
    const Engine engine(ck, 1);
    const std::vector<int64_t> ids = {1, 40, 77, 300, 12};
    const int64_t token = 123;
    const Attribution a = attribute_tokens(engine, ids, 4, token, {}, everything(ck, 2));
    const json ref = reference(dir / "m", ids, token);
    CHECK(a.logit == doctest::Approx(ref["logit"].get<double>()).epsilon(1e-4));
    REQUIRE(a.promoters.size() == 2);
    REQUIRE(a.ablated == 2);
    double sum = 0;
    for (const NeuronContribution& n : a.promoters) {
        CAPTURE(n.id.index);
        const double want = ref["contributions"][0][n.id.index];
        CHECK(n.contribution == doctest::Approx(want).epsilon(1e-4).scale(1e-6));
        sum += n.contribution;
        // Zeroed: numpy's logit with the neuron replaced by 0, minus the unhooked one.
        const json zeroed = reference(dir / "m", ids, token, {{"mode", "replace"}, {"layers", {0}}, {"neurons", {n.id.index}}, {"alpha", {0.0}}});
        CHECK(n.ablation == doctest::Approx(zeroed["logit"].get<double>() - ref["logit"].get<double>()).epsilon(1e-3).scale(1e-5));
    }
    CHECK(a.ffn_total == doctest::Approx(sum));
    CHECK(a.layer_sums.size() == 1);
    CHECK(a.promoters[0].contribution >= a.promoters[1].contribution);
    CHECK(a.suppressors[0].contribution <= a.suppressors[1].contribution);
}

TEST_CASE("attribution: on two layers every neuron's contribution is numpy's, and a planted up neuron the hook drives ranks first") {
    test::PlantedUp f;
    const std::vector<int64_t> ids = {1, 5, 9, 100, 33, 250};
    const Attribution a = attribute_tokens(f.engine, ids, 5, f.up, {}, everything(f.ck, 0));
    const json ref = reference(f.dir / "m", ids, f.up);
    double largest = 0;
    for (const auto& layer : ref["contributions"])
        for (const auto& c : layer) largest = std::max(largest, std::abs(c.get<double>()));
    for (const NeuronContribution& n : a.promoters) {
        CAPTURE(n.id.layer);
        CAPTURE(n.id.index);
        CHECK(std::abs(n.contribution - ref["contributions"][n.id.layer][n.id.index].get<double>()) <= 1e-4 * largest);
    }

    // With L1:17 (planted on `up`) replaced by 3, it is the strongest promoter of `up`, and zeroing
    // it takes away about what it added (it writes into the last layer: only the norm's scale moves).
    const FfnHook hook = ffn_hook_make({{1, 17}}, HookMode::replace, 3.0f);
    AttributionParams p;
    p.top = 5;
    p.ablate = 5;
    const Attribution driven = attribute_tokens(f.engine, ids, 5, f.up, hook, p);
    REQUIRE(!driven.promoters.empty());
    CHECK(driven.promoters[0].id == NeuronId{1, 17});
    CHECK(driven.promoters[0].activation == 3.0f);
    CHECK(driven.promoters[0].ablated);
    CHECK(driven.promoters[0].ablation < 0);
    CHECK(driven.promoters[0].ablation == doctest::Approx(-driven.promoters[0].contribution).epsilon(0.5));
    CHECK(driven.ablated == 5);
}

TEST_CASE("cli.attribute: a table and a file of the strongest neurons, and a position past the text, an unknown token or a set for another model is one line") {
    test::PlantedUp f;
    test::TempDir tmp;
    const std::string model = (f.dir / "m").string(), out = (tmp / "a.json").string();
    auto r = test::run_interp("attribute " + test::quote(model) + " --text \"the arm moves\" --token up --top 4 --ablate 3 --out " + test::quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("promoting the token") != std::string::npos);
    CHECK(r.out.find("zeroing 3 neurons") != std::string::npos);
    const json j = json::parse(test::read_file(out));
    CHECK(j["schema"] == "interp.attribution/1");
    CHECK(j["promoters"].size() == 4);
    CHECK(j["token"] == f.up);
    CHECK(j.contains("provenance"));

    r = test::run_interp("attribute " + test::quote(model) + " --text \"the arm moves\" --position 40");
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("--position: 40 is past the text's") != std::string::npos);
    r = test::run_interp("attribute " + test::quote(model) + " --text \"the arm\" --token zzqqxx");
    CHECK(r.status == 1);
    CHECK(r.err.find("--token: 'zzqqxx' is not one piece") != std::string::npos);
    const std::string other = (tmp / "other-set.json").string();
    test::write_neuron_set(other, model, {{1, 17}}, "xxh3:0000000000000000");
    r = test::run_interp("attribute " + test::quote(model) + " --text \"the arm\" --set " + test::quote(other));
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("xxh3:0000000000000000") != std::string::npos);
}

TEST_CASE("cli.attribute: a step of the embedded policy attributes the word its phrase said, and a step past the episode is one line") {
    test::TempDir tmp;
    const std::string out = (tmp / "step.json").string();
    auto r = test::run_interp("attribute --policy " + test::quote(test::tiny_policy()) +
                              " --suite goal --task 1 --seed 0 --step 25 --slot x --top 3 --ablate 2 --out " + test::quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("goal/close_drawer seed 0 step 25, slot x (the phrase said: ") != std::string::npos);
    const json j = json::parse(test::read_file(out));
    CHECK(j["input"]["slot"] == "x");
    CHECK(j["input"]["step"] == 25);
    CHECK(j["promoters"].size() == 3);
    CHECK(j["ablation"]["neurons"] == 2);
    r = test::run_interp("attribute --policy " + test::quote(test::tiny_policy()) + " --suite goal --task 1 --step 5000");
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("--step: 5000 is past the episode's end: goal/close_drawer seed 0 stops after 300 steps") != std::string::npos);
    r = test::run_interp("attribute --policy " + test::quote(test::tiny_policy()) + " --suite goal --task 1 --step 3 --slot w");
    CHECK(r.status == 1);
    CHECK(r.err.find("--slot: 'w' is not a slot of the policy's phrase (z, x, y, speed, gripper)") != std::string::npos);
}
