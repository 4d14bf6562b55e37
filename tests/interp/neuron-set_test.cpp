// The neuron files' one reader and writer: what is written reads back as the same structs, files
// in the older hand-written shape still read, and each malformed field is one error naming the
// file and the field.
#include "interp/neuron-set.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "interp/filter.h"
#include "interp/match.h"
#include "interp/motion-fixture.h"
#include "src/core/json-file.h"

using namespace interp;
using namespace interp::model;
using Json = nlohmann::ordered_json;

TEST_CASE("neuron files: candidates and a neuron set read back as the structs written, byte for byte on disk") {
    test::MotionFixture f;
    const Checkpoint ck(f.model.string());
    const ProjectionCache cache(f.cache.string());
    const auto search = search_open(embeddings::SearchChoice::exact, cache, ck, 2);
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
    const NeuronSet s = filter_candidates(c, cpath, {{3, 50, true, "kept by hand", "2026-12-13T10:04:05Z"}, {4, 10, false, "no", ""}}, p);
    CHECK(s.neurons.size() == 4);
    CHECK(s.considered.size() == c.neurons.size());
    const std::string spath = (f.dir / "s.json").string(), spath2 = (f.dir / "s2.json").string();
    neuron_set_write(spath, s);
    const NeuronSet sback = neuron_set_read(spath);
    CHECK(sback == s);
    CHECK(sback.manual_decisions[0].reason == "kept by hand");
    CHECK(sback.manual_decisions[0].time == "2026-12-13T10:04:05Z");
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
        {base + R"({"layer": 1, "index": 2, "cosine": "high"}]})", "set.json: neurons[0].cosine: expected a finite number in [-1.001, 1.001]"},
        {base + R"({"layer": 1, "index": 2, "cosine": 1e300}]})", "set.json: neurons[0].cosine: expected a finite number in [-1.001, 1.001], got 1e+300"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "purity": 1.5}]})", "set.json: neurons[0].purity: expected a finite number in [0, 1], got 1.5"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "cosines": {"up": null}}]})", "set.json: neurons[0].cosines.up: expected a finite number in [-1.001, 1.001]"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "top_tokens": [{"id": 1}, {"id": "a"}]}]})", "set.json: neurons[0].top_tokens[1].id: expected an integer"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "decision": "maybe"}]})", "set.json: neurons[0].decision: 'maybe' must be"},
        {base + R"({"layer": 1, "index": 2, "cosine": 0.5, "suggested": true}]})", "set.json: neurons[0].suggested: expected a string"},
        {base + R"(], "considered": [3]})", "set.json: considered[0]: expected an object"},
        {base + R"(], "manual_decisions": [{"layer": 1, "index": 2}]})", "set.json: manual_decisions[0].decision: missing"},
        {base + R"(], "manual_decisions": [{"layer": 1, "index": 2, "decision": "maybe"}]})",
         "set.json: manual_decisions[0].decision: 'maybe' must be \"keep\" or \"reject\""},
        {base + R"(], "manual_decisions": [{"layer": 1, "index": 2, "decision": "keep"}, {"layer": "x", "index": 2, "decision": "keep"}]})",
         "set.json: manual_decisions[1].layer: expected an integer"},
        {base + R"(], "manual_decisions": [{"layer": 1, "index": 2, "decision": "keep", "time": 3}]})", "set.json: manual_decisions[0].time: expected a string"},
        {base + R"(], "manual_decisions": [{"layer": 1, "index": 2, "decision": "keep"}, {"layer": 1, "index": 2, "decision": "reject"}]})",
         "set.json: manual_decisions[1]: neuron 1:2 already decided in manual_decisions[0]"},
        {base + R"(], "manual_decisions": {}})", "set.json: manual_decisions: expected a list"},
        {R"({"schema": "interp.neuron_set/1", "model": {"fingerprint": "fp", "d_ff": 128}, "neurons": [{"layer": 1, "index": 5, "flat": 12345, "cosine": 0.5}]})",
         "set.json: neurons[0].flat: 12345 is not neuron 1:5 (layer * d_ff + index = 133)"},
        {R"({"schema": "interp.neuron_set/1", "model": {"fingerprint": "fp", "d_ff": 128}, "neurons": [], "considered": [{"layer": 1, "index": 5, "flat": 5, "cosine": 0.5}]})",
         "set.json: considered[0].flat: 5 is not neuron 1:5 (layer * d_ff + index = 133)"},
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

TEST_CASE("neuron files: a flat index is checked only where the model's d_ff is known") {
    const std::string neurons = R"("neurons": [{"layer": 1, "index": 5, "flat": 133, "cosine": 0.5}]})";
    CHECK(candidates_from_json(Json::parse(R"({"schema": "interp.candidates/1", "model": {"fingerprint": "fp", "d_ff": 128}, )" + neurons),
                               "c.json").neurons[0].flat == 133);
    const std::string unknown = R"({"schema": "interp.candidates/1", "model": {"fingerprint": "fp"}, "neurons": [{"layer": 1, "index": 5, "flat": 12345, "cosine": 0.5}]})";
    CHECK(candidates_from_json(Json::parse(unknown), "c.json").neurons[0].flat == 12345);  // nothing to check it against
}

TEST_CASE("neuron files: a decisions file in the README's shape reads, writes back and reads the same") {
    test::TempDir dir;
    const std::string path = (dir / "d.json").string(), again = (dir / "d2.json").string();
    test::write_file(path, R"([{"layer": 12, "index": 77, "decision": "reject", "reason": "half of its mass is on ▁open"},
                              {"layer": 9, "index": 117, "decision": "keep"},
                              {"layer": 3, "index": 4, "decision": "keep", "reason": "", "time": "2026-12-13T10:04:05Z"}])");
    const std::vector<Decision> d = decisions_read(path);
    REQUIRE(d.size() == 3);
    CHECK(d[0] == Decision{12, 77, false, "half of its mass is on \xe2\x96\x81open", ""});
    CHECK(d[1] == Decision{9, 117, true, "", ""});
    CHECK(d[2].time == "2026-12-13T10:04:05Z");
    json_write_file(again, decisions_to_json(d));
    CHECK(decisions_read(again) == d);
    test::write_file(path, R"({"layer": 1})");
    CHECK(test::error_of([&] { decisions_read(path); }).rfind(path + ": not a JSON list of decisions", 0) == 0);
    test::write_file(path, R"([{"layer": 1, "index": 2, "decision": "keep"}, 7])");
    CHECK(test::error_of([&] { decisions_read(path); }) == path + ": decisions[1]: expected an object");
    test::write_file(path, R"([{"layer": 1, "index": 4294967296, "decision": "keep"}])");
    CHECK(test::error_of([&] { decisions_read(path); }) == path + ": decisions[0].index: out of range");
}

TEST_CASE("neuron files: a set for another model, or naming a neuron the model lacks, is refused with one line") {
    const ModelInfo model{"fp:a", "/m", 8, 128, 128, 1024, ""};
    Neuron n;
    n.layer = 7, n.index = 127;
    CHECK(test::error_of([&] { neurons_check_fit(model, {n}, "s.json", model); }).empty());
    ModelInfo other = model;
    other.fingerprint = "fp:b";
    CHECK(test::error_of([&] { neurons_check_fit(model, {n}, "s.json", other); }) ==
          "s.json: made for another model (fingerprint fp:a; /m is fp:b): interp match and filter make neurons of this one");
    n.index = 128;
    CHECK(test::error_of([&] { neurons_check_fit(model, {n}, "s.json", model); }) ==
          "s.json: neuron 7:128 does not exist in /m (8 layers of 128 neurons)");
}
