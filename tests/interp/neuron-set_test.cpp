// The neuron files' one reader and writer: what is written reads back as the same structs, files
// in the older hand-written shape still read, and each malformed field is one error naming the
// file and the field.
#include "interp/neuron-set.h"

#include <doctest/doctest.h>

#include "core/json-file.h"
#include "helpers.h"
#include "interp/filter.h"
#include "interp/match.h"
#include "interp/motion-fixture.h"

using namespace interp;
using Json = nlohmann::ordered_json;

TEST_CASE("neuron files: candidates and a neuron set read back as the structs written, byte for byte on disk") {
    test::MotionFixture f;
    const Checkpoint ck(f.model.string());
    const ProjectionCache cache(f.cache.string());
    const auto search = search_open(SearchChoice::exact, cache, ck, 2);
    const Candidates c = candidates_of(match_concept(cache, ck, *search, concept_named("motion"), MatchParams{}), ck, cache);
    REQUIRE(c.neurons.size() >= 8);
    REQUIRE(c.queries.size() == 6);
    const std::string cpath = (f.dir / "c.json").string(), cpath2 = (f.dir / "c2.json").string();
    candidates_write(cpath, c);
    const Candidates back = candidates_read(cpath);
    CHECK(back == c);
    CHECK(back.neurons[0].cosines.size() == 6);
    CHECK(back.neurons[0].cosines[0].first == "\xe2\x96\x81up");  // query order, not alphabetical
    candidates_write(cpath2, back);
    CHECK(test::read_file(cpath) == test::read_file(cpath2));

    FilterParams p;
    p.automatic = true;
    p.keep = 4;
    p.decisions_path = "d.json";
    const NeuronSet s = filter_candidates(c, cpath, {{3, 50, true, "kept by hand"}, {4, 10, false, "no"}}, p);
    CHECK(s.neurons.size() == 4);
    CHECK(s.considered.size() == c.neurons.size());
    const std::string spath = (f.dir / "s.json").string(), spath2 = (f.dir / "s2.json").string();
    neuron_set_write(spath, s);
    const NeuronSet sback = neuron_set_read(spath);
    CHECK(sback == s);
    CHECK(sback.manual_decisions[0].reason == "kept by hand");
    neuron_set_write(spath2, sback);
    CHECK(test::read_file(spath) == test::read_file(spath2));
    CHECK(test::error_of([&] { candidates_read(spath); }) == spath + ": schema 'interp.neuron_set/1', expected 'interp.candidates/1'");
}

TEST_CASE("neuron files: a file with only the required fields reads, with the documented defaults") {
    const Json j = Json::parse(R"({"schema": "interp.candidates/1", "model": {"fingerprint": "fp", "d_ff": 100},
        "neurons": [{"layer": 2, "index": 7, "cosine": 0.5}, {"layer": 1, "index": 3, "cosine": 0.25, "suggested": "keep"}]})");
    const Candidates c = candidates_from_json(j, "c.json");
    REQUIRE(c.neurons.size() == 2);
    CHECK(c.neurons[0].rank == 1);
    CHECK(c.neurons[1].rank == 2);
    CHECK(c.neurons[0].flat == 207);
    CHECK_FALSE(c.neurons[0].suggest_keep);
    CHECK(c.neurons[1].suggest_keep);
    CHECK(c.parameters.search == "exact");
    CHECK(c.neurons[0].decision == Verdict::undecided);
}

TEST_CASE("neuron files: each malformed field is one error naming the file and the field") {
    const std::string base = R"({"schema": "interp.neuron_set/1", "model": {"fingerprint": "fp"}, "neurons": [)";
    const std::string good = R"({"layer": 1, "index": 2, "cosine": 0.5})";
    struct Case {
        std::string text, message;
    };
    const std::vector<Case> cases = {
        {"[]", "set.json: not an interp file (no 'schema')"},
        {R"({"schema": 3})", "set.json: schema: expected a string"},
        {R"({"schema": "interp.neuron_set/1", "neurons": []})", "set.json: model: missing"},
        {R"({"schema": "interp.neuron_set/1", "model": {"fingerprint": 1}, "neurons": []})", "set.json: model.fingerprint: expected a string"},
        {R"({"schema": "interp.neuron_set/1", "model": {"fingerprint": "fp"}})", "set.json: neurons: missing"},
        {R"({"schema": "interp.neuron_set/1", "model": {"fingerprint": "fp"}, "neurons": {}})", "set.json: neurons: expected a list"},
        {base + good + "," + good + "," + good + R"(, {"layer": "3", "index": 2, "cosine": 0.5}]})", "set.json: neurons[3].layer: expected an integer"},
        {base + R"({"layer": 1.5, "index": 2, "cosine": 0.5}]})", "set.json: neurons[0].layer: expected an integer"},
        {base + R"({"layer": -1, "index": 2, "cosine": 0.5}]})", "set.json: neurons[0].layer: must not be negative"},
        {base + R"({"layer": 18446744073709551615, "index": 2, "cosine": 0.5}]})", "set.json: neurons[0].layer: out of range"},
        {base + R"({"layer": 1, "index": 2}]})", "set.json: neurons[0].cosine: missing"},
        {base + R"({"layer": 1, "index": 2, "cosine": "high"}]})", "set.json: neurons[0].cosine: expected a number"},
        {base + R"({"layer": 1, "index": 2, "cosine": 1e300}]})", "set.json: neurons[0].cosine: out of range"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "cosines": {"up": null}}]})", "set.json: neurons[0].cosines.up: expected a number"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "top_tokens": [{"id": 1}, {"id": "a"}]}]})", "set.json: neurons[0].top_tokens[1].id: expected an integer"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "decision": "maybe"}]})", "set.json: neurons[0].decision: 'maybe' must be"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "suggested": true}]})", "set.json: neurons[0].suggested: expected a string"},
        {base + R"(], "considered": [3]})", "set.json: considered[0]: expected an object"},
        {base + R"(], "manual_decisions": [{"layer": 1, "index": 2}]})", "set.json: manual_decisions[0].decision: expected \"keep\" or \"reject\""},
        {base + R"(], "parameters": {"keep": true}})", "set.json: parameters.keep: expected an integer"},
        {base + R"(], "concept": {"queries": [{"word": "up", "ids": [1, "x"]}]}})", "set.json: concept.queries[0].ids[1]: expected an integer"},
    };
    for (const auto& c : cases) {
        CAPTURE(c.text);
        const std::string err = test::error_of([&] { neuron_set_from_json(Json::parse(c.text), "set.json"); });
        CHECK_MESSAGE(err.rfind(c.message, 0) == 0, err);
        CHECK(err.find('\n') == std::string::npos);
    }
}

TEST_CASE("neuron files: a set for another model, or naming a neuron the model lacks, is refused with one line") {
    const ModelInfo model{"fp:a", "/m", 8, 128, 128, 1024};
    Neuron n;
    n.layer = 7, n.index = 127;
    CHECK(test::error_of([&] { neurons_check_fit(model, {n}, "s.json", model); }).empty());
    ModelInfo other = model;
    other.fingerprint = "fp:b";
    CHECK(test::error_of([&] { neurons_check_fit(model, {n}, "s.json", other); }) ==
          "s.json: made for another model (fingerprint fp:a; /m is fp:b)");
    n.index = 128;
    CHECK(test::error_of([&] { neurons_check_fit(model, {n}, "s.json", model); }) ==
          "s.json: neuron 7:128 does not exist in /m (8 layers of 128 neurons)");
}
