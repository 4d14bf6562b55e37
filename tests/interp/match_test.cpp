#include "interp/match.h"

#include <algorithm>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/motion-fixture.h"
#include "interp/neuron-set.h"
#include "src/core/json-file.h"

using namespace interp;
using namespace interp::model;
using test::MotionFixture;
using test::fixture_params;
using nlohmann::json;

namespace {

bool has(const json& neurons, int64_t layer, int64_t index) {
    return std::any_of(neurons.begin(), neurons.end(), [&](const json& n) { return n["layer"] == layer && n["index"] == index; });
}

}  // namespace

TEST_CASE("match: every planted motion neuron is a candidate — filter --auto keeps them and drops the distractors") {
    MotionFixture f;
    auto r = test::run_interp("match --cache " + test::quote(f.cache.string()) + " --model " + test::quote(f.model.string()) +
                              " --concept motion --out " + test::quote((f.dir / "cand.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("concept motion") != std::string::npos);
    CHECK(r.out.find("candidates per layer") != std::string::npos);
    const json cand = json_read_file((f.dir / "cand.json").string());
    CHECK(cand["schema"] == "interp.candidates/1");
    CHECK(cand["concept"]["queries"].size() == 6);
    const auto& neurons = cand["neurons"];
    const std::vector<std::tuple<int, int, std::string>> planted = {{4, 10, "up"},    {5, 20, "down"},    {6, 30, "left"},
                                                                    {6, 31, "right"}, {7, 40, "forward"}, {7, 127, "backward"}};
    for (const auto& [layer, index, word] : planted) {
        CAPTURE(word);
        auto it = std::find_if(neurons.begin(), neurons.end(), [&](const json& n) { return n["layer"] == layer && n["index"] == index; });
        REQUIRE(it != neurons.end());
        CHECK((*it)["matched_token"] == word);
        CHECK((*it)["cosine"].get<double>() > 0.9);
        CHECK((*it)["purity"].get<double>() > 0.9);
        CHECK((*it)["flat"] == layer * 128 + index);
        CHECK((*it)["top_tokens"].size() == 20);
    }
    CHECK(has(neurons, 3, 50));  // the polysemantic ones are candidates...
    CHECK(has(neurons, 5, 60));
    CHECK(neurons[0]["cosine"].get<double>() >= neurons[neurons.size() - 1]["cosine"].get<double>());

    r = test::run_interp("filter " + test::quote((f.dir / "cand.json").string()) + " --auto --out " +
                         test::quote((f.dir / "set.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const json set = json_read_file((f.dir / "set.json").string());
    CHECK(set["schema"] == "interp.neuron_set/1");
    CHECK(set["neurons"].size() == 6);  // ...but only the six pure motion neurons are kept
    for (const auto& [layer, index, word] : planted) CHECK(has(set["neurons"], layer, index));
    CHECK_FALSE(has(set["neurons"], 3, 50));
    CHECK_FALSE(has(set["neurons"], 5, 60));
    CHECK_FALSE(has(set["neurons"], 2, 70));
    CHECK(set["considered"].size() == neurons.size());
    for (const auto& c : set["considered"]) CHECK(c["decided_by"] == "auto");

    r = test::run_interp("set show " + test::quote((f.dir / "set.json").string()) + " --model " + test::quote(f.model.string()));
    CHECK(r.status == 0);
    CHECK(r.out.find("6 neurons") != std::string::npos);
}

TEST_CASE("filter: a person's decisions win over the suggestion and are kept verbatim") {
    MotionFixture f;
    const auto cand = f.dir / "cand.json", set = f.dir / "set.json", decisions = f.dir / "decisions.json";
    REQUIRE(test::run_interp("match --quiet --cache " + test::quote(f.cache.string()) + " --model " + test::quote(f.model.string()) +
                             " --concept motion --out " + test::quote(cand.string())).status == 0);
    test::write_file(decisions, R"([{"layer": 4, "index": 10, "decision": "reject", "reason": "tokens about <pickup> & \"lift\""},
                                    {"layer": 3, "index": 50, "decision": "keep", "reason": "left is what matters"}])");
    auto r = test::run_interp("filter " + test::quote(cand.string()) + " --auto --decisions " +
                              test::quote(decisions.string()) + " --out " + test::quote(set.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const json s = json_read_file(set.string());
    CHECK(s["neurons"].size() == 6);  // five pure motion neurons by --auto, one polysemantic by a person
    CHECK_FALSE(has(s["neurons"], 4, 10));
    CHECK(has(s["neurons"], 3, 50));
    CHECK(s["manual_decisions"].size() == 2);
    CHECK(s["manual_decisions"][0]["reason"] == "tokens about <pickup> & \"lift\"");
    for (const auto& c : s["considered"])
        if (c["layer"] == 4 && c["index"] == 10) {
            CHECK(c["decision"] == "reject");
            CHECK(c["decided_by"] == "person");
            CHECK(c["reason"] == "tokens about <pickup> & \"lift\"");
        }
    CHECK(s["source"]["decisions"] == decisions.string());
    // The set's neurons keep the candidates' (cosine) order, the person's keep among them.
    std::vector<std::pair<int64_t, int64_t>> in_order;
    for (const auto& c : s["considered"])
        if (c["in_set"].get<bool>()) in_order.emplace_back(c["layer"], c["index"]);
    REQUIRE(in_order.size() == s["neurons"].size());
    for (size_t i = 0; i < in_order.size(); ++i) CHECK(in_order[i] == std::make_pair(s["neurons"][i]["layer"].get<int64_t>(), s["neurons"][i]["index"].get<int64_t>()));

    // A set too small for every keep takes the person's first: 3:50 ranks below the pure neurons.
    r = test::run_interp("filter " + test::quote(cand.string()) + " --auto --keep 2 --decisions " + test::quote(decisions.string()) +
                         " --out " + test::quote(set.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const json small = json_read_file(set.string());
    CHECK(small["neurons"].size() == 2);
    CHECK(has(small["neurons"], 3, 50));
    CHECK(r.out.find("kept but left out, the set being full at --keep 2: ") != std::string::npos);
}

TEST_CASE("match and filter: bad input gets one line, exit status 1, and nothing written") {
    MotionFixture f;
    const auto out = f.dir / "out.json";
    const std::string model_args = " --model " + test::quote(f.model.string());
    const std::string base = "match --cache " + test::quote(f.cache.string()) + " --out " + test::quote(out.string()) + model_args;
    struct Case {
        std::string args, message;
    };
    // A second model of the same shape, for "from another model".
    SynthParams other = fixture_params();
    other.seed = 42;
    test::synth(f.dir / "other", other);
    const auto cand = f.dir / "cand.json";
    REQUIRE(test::run_interp("match --cache " + test::quote(f.cache.string()) + model_args + " --quiet --concept motion --out " +
                             test::quote(cand.string())).status == 0);
    test::write_file(f.dir / "notlist.json", R"({"layer": 1})");
    test::write_file(f.dir / "nofield.json", R"([{"layer": 1, "decision": "keep"}])");
    test::write_file(f.dir / "layer.json", R"([{"layer": 4, "index": 10, "decision": "keep"}, {"layer": "x", "index": 10, "decision": "keep"}])");
    test::write_file(f.dir / "verdict.json", R"([{"layer": 4, "index": 10, "decision": "maybe"}])");
    test::write_file(f.dir / "twice.json", R"([{"layer": 4, "index": 10, "decision": "keep"}, {"layer": 4, "index": 10, "decision": "reject"}])");
    test::write_file(f.dir / "stranger.json", R"([{"layer": 0, "index": 0, "decision": "keep"}])");
    test::write_file(f.dir / "concept.json", R"({"schema": "interp.concept/1", "name": "x", "words": []})");
    const std::string filter = "filter " + test::quote(cand.string()) + " --out " + test::quote(out.string());
    const std::vector<Case> cases = {
        {base + " --concept colour", "unknown concept 'colour' (known: "},
        {base + " --tokens up,\xce\xb6\xce\xb6\xce\xb6", "word '\xce\xb6\xce\xb6\xce\xb6' is not in the vocabulary"},
        {base + " --concept-file " + test::quote((f.dir / "concept.json").string()), "concept.json: 'words' must be a non-empty list"},
        {"match --cache " + test::quote(f.cache.string()) + " --model " + test::quote((f.dir / "other").string()) + " --concept motion --out " + test::quote(out.string()),
         "cache.safetensors: computed from another model"},
        {filter + " --decisions " + test::quote((f.dir / "notlist.json").string()), "notlist.json: not a JSON list of decisions"},
        {filter + " --decisions " + test::quote((f.dir / "nofield.json").string()), "nofield.json: decisions[0].index: missing"},
        {filter + " --decisions " + test::quote((f.dir / "layer.json").string()), "layer.json: decisions[1].layer: expected an integer"},
        {filter + " --decisions " + test::quote((f.dir / "verdict.json").string()),
         "verdict.json: decisions[0].decision: 'maybe' must be \"keep\" or \"reject\""},
        {filter + " --decisions " + test::quote((f.dir / "twice.json").string()), "twice.json: decisions[1]: neuron 4:10 already decided in decisions[0]"},
        {filter + " --decisions " + test::quote((f.dir / "stranger.json").string()), "stranger.json: decisions[0]: neuron 0:0 is not among the candidates"},
        {"filter " + test::quote(f.cache.string()) + " --auto --out " + test::quote(out.string()), "cache.safetensors: not valid JSON"},
    };
    for (const auto& c : cases) {
        CAPTURE(c.args);
        auto r = test::run_interp(c.args);
        CHECK(r.status == 1);
        CHECK(test::line_count(r.err) == 1);
        CHECK_MESSAGE(r.err.find(c.message) != std::string::npos, r.err);
        CHECK_FALSE(test::fs::exists(out));
    }
    // Neither way of deciding is bad usage.
    const auto usage = test::run_interp(filter);
    CHECK(usage.status == 2);
    CHECK(test::usage_message(usage.err) == "--decisions: give --decisions FILE, --auto, or both\n");
    // A set checked against another model.
    REQUIRE(test::run_interp(filter + " --auto --quiet").status == 0);
    auto r = test::run_interp("set show " + test::quote(out.string()) + " --model " + test::quote((f.dir / "other").string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("out.json: made for another model") != std::string::npos);
}

TEST_CASE("match: a word the tokenizer splits is queried by the mean of its pieces, and says so") {
    MotionFixture f;
    auto r = test::run_interp("match --cache " + test::quote(f.cache.string()) + " --model " + test::quote(f.model.string()) +
                              " --tokens up,zqxvbwup");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("split: the query is the mean of these pieces' embeddings") != std::string::npos);
}

TEST_CASE("match --index: the hnswlib index beside the cache returns the planted neurons exact search returns") {
    MotionFixture f;
    const std::string args = "match --cache " + test::quote(f.cache.string()) + " --model " + test::quote(f.model.string()) +
                             " --concept motion --out ";
    const auto exact_path = f.dir / "exact.json", index_path = f.dir / "index.json", fallback_path = f.dir / "fallback.json";
    auto r = test::run_interp(args + test::quote(fallback_path.string()) + " --index");  // no index yet: exact search
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("(exact search)") != std::string::npos);
    REQUIRE(test::run_interp("index build --cache " + test::quote(f.cache.string()) + " --model " + test::quote(f.model.string()) +
                             " --sketch-dim 32").status == 0);
    r = test::run_interp(args + test::quote(exact_path.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("(exact search)") != std::string::npos);
    r = test::run_interp(args + test::quote(index_path.string()) + " --index");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("(index search)") != std::string::npos);

    const json exact = json_read_file(exact_path.string()), index = json_read_file(index_path.string());
    CHECK(exact["parameters"]["search"] == "exact");
    CHECK(index["parameters"]["search"] == "index");
    const std::vector<std::pair<int, int>> planted = {{4, 10}, {5, 20}, {6, 30}, {6, 31}, {7, 40}, {7, 127}, {3, 50}, {5, 60}};
    for (const auto& [layer, index_in_layer] : planted) {
        CAPTURE(layer);
        CAPTURE(index_in_layer);
        CHECK(has(exact["neurons"], layer, index_in_layer));
        CHECK(has(index["neurons"], layer, index_in_layer));
    }
    // The planted neurons lead both lists, in the same order and with the same (exact) cosines.
    for (size_t i = 0; i < 6; ++i) {
        CHECK(exact["neurons"][i]["layer"] == index["neurons"][i]["layer"]);
        CHECK(exact["neurons"][i]["index"] == index["neurons"][i]["index"]);
        CHECK(exact["neurons"][i]["cosine"] == index["neurons"][i]["cosine"]);
    }
}
