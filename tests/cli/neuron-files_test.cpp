// A malformed or foreign neuron file meets the same reader whichever command opens it: filter,
// report, ui and forward each print the same one line naming the file and the field, exit 1, and
// write nothing.
#include <doctest/doctest.h>

#include "helpers.h"
#include "interp/motion-fixture.h"
#include "src/core/json-file.h"

using test::quote;

namespace {

struct Files : test::MotionFixture {
    test::fs::path candidates = dir / "cand.json", set = dir / "set.json", out = dir / "out";
    Files() {
        REQUIRE(test::run_interp("match -q --cache " + quote(cache.string()) + " --model " + quote(model.string()) +
                                 " --concept motion --out " + quote(candidates.string())).status == 0);
        REQUIRE(test::run_interp("filter -q " + quote(candidates.string()) + " --auto --out " + quote(set.string())).status == 0);
    }
    // Every command that reads a candidates file (`cand`) or a neuron set (`neurons`), writing to `out`.
    std::vector<std::string> commands(const test::fs::path& cand, const test::fs::path& neurons) const {
        const std::string m = " --model " + quote(model.string()), o = quote(out.string());
        return {"filter " + quote(cand.string()) + " --auto --out " + o,
                "report" + m + " --candidates " + quote(cand.string()) + " --out " + o,
                "report" + m + " --set " + quote(neurons.string()) + " --out " + o,
                "ui --headless --frames 1" + m + " --cache " + quote(cache.string()) + " --candidates " + quote(cand.string()) +
                    " --session " + o + " --out " + o + "-set --screenshot " + o + ".png",
                "forward " + quote(model.string()) + " --ids 1,5,9 --set " + quote(neurons.string()) + " --out " + o};
    }
    void expect_refused(const test::fs::path& cand, const test::fs::path& neurons, const std::string& cand_error,
                        const std::string& set_error) const {
        for (const auto& args : commands(cand, neurons)) {
            CAPTURE(args);
            const auto r = test::run_interp(args);
            const bool reads_set = args.rfind("forward", 0) == 0 || args.find(" --set ") != std::string::npos;
            CHECK(r.status == 1);
            CHECK(r.err == "interp: " + (reads_set ? set_error : cand_error) + "\n");
            CHECK(r.out.empty());
            for (const char* suffix : {"", "-set", ".png"}) CHECK_FALSE(test::fs::exists(out.string() + suffix));
        }
    }
};

void edit(const test::fs::path& from, const test::fs::path& to, const std::function<void(nlohmann::ordered_json&)>& change) {
    nlohmann::ordered_json j = interp::json_read_file_ordered(from.string());
    change(j);
    interp::json_write_file(to.string(), j);
}

}  // namespace

TEST_CASE("cli: a malformed neuron field gives the same one line through filter, report, ui and forward") {
    Files f;
    const auto cand = f.dir / "bad-cand.json", set = f.dir / "bad-set.json";
    edit(f.candidates, cand, [](auto& j) { j["neurons"][3]["layer"] = "four"; });
    edit(f.set, set, [](auto& j) { j["neurons"][3]["layer"] = "four"; });
    f.expect_refused(cand, set, cand.string() + ": neurons[3].layer: expected an integer",
                     set.string() + ": neurons[3].layer: expected an integer");
}

TEST_CASE("cli: neuron files of another model, or naming neurons it lacks, are refused with one line by every reader") {
    Files f;
    const auto cand = f.dir / "other-cand.json", set = f.dir / "other-set.json";
    edit(f.candidates, cand, [](auto& j) { j["model"]["fingerprint"] = "xxh3:0000"; });
    edit(f.set, set, [](auto& j) { j["model"]["fingerprint"] = "xxh3:0000"; });
    const std::string fp = interp::json_read_file(f.set.string())["model"]["fingerprint"];
    const std::string tail = ": made for another model (fingerprint xxh3:0000; " + f.model.string() + " is " + fp + "): interp match and filter make neurons of this one";
    // filter does not open the model: it carries the fingerprint over, and the set is checked where it is used.
    for (const auto& args : f.commands(cand, set)) {
        if (args.rfind("filter", 0) == 0) continue;
        CAPTURE(args);
        const auto r = test::run_interp(args);
        const bool reads_set = args.rfind("forward", 0) == 0 || args.find(" --set ") != std::string::npos;
        CHECK(r.status == 1);
        CHECK(r.err == "interp: " + (reads_set ? set : cand).string() + tail + "\n");
        CHECK_FALSE(test::fs::exists(f.out));
    }
    const auto missing = f.dir / "missing-set.json";
    edit(f.set, missing, [](auto& j) {
        j["neurons"][0]["index"] = 128;
        j["neurons"][0]["flat"] = j["neurons"][0]["layer"].template get<int64_t>() * 128 + 128;  // consistent, but past d_ff
    });
    const auto r = test::run_interp("forward " + quote(f.model.string()) + " --ids 1,5 --set " + quote(missing.string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + missing.string() + ": neuron " + std::to_string(interp::json_read_file(missing.string())["neurons"][0]["layer"].get<int>()) +
                       ":128 does not exist in " + f.model.string() + " (8 layers of 128 neurons)\n");
}

TEST_CASE("cli: a malformed decision gives the same one line through filter --decisions, a set's manual_decisions and ui --session") {
    Files f;
    const nlohmann::ordered_json bad = {{"layer", "four"}, {"index", 10}, {"decision", "keep"}};
    const auto decisions = f.dir / "bad-decisions.json", set = f.dir / "bad-manual-set.json", session = f.dir / "bad.session.json";
    interp::json_write_file(decisions.string(), nlohmann::ordered_json::array({bad}));
    edit(f.set, set, [&](auto& j) { j["manual_decisions"] = nlohmann::ordered_json::array({bad}); });
    const std::string fp = interp::json_read_file(f.candidates.string())["model"]["fingerprint"];
    const nlohmann::ordered_json session_json = {{"schema", "interp.ui_session/1"}, {"model", {{"fingerprint", fp}}},
                                                 {"decisions", nlohmann::ordered_json::array({bad})}};
    interp::json_write_file(session.string(), session_json);
    const std::string session_text = test::read_file(session);
    const std::string m = " --model " + quote(f.model.string()), o = quote(f.out.string());
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"filter " + quote(f.candidates.string()) + " --decisions " + quote(decisions.string()) + " --out " + o,
         decisions.string() + ": decisions[0].layer: expected an integer"},
        {"report" + m + " --set " + quote(set.string()) + " --out " + o, set.string() + ": manual_decisions[0].layer: expected an integer"},
        {"forward " + quote(f.model.string()) + " --ids 1,5,9 --set " + quote(set.string()) + " --out " + o,
         set.string() + ": manual_decisions[0].layer: expected an integer"},
        {"ui --headless --frames 1" + m + " --cache " + quote(f.cache.string()) + " --candidates " + quote(f.candidates.string()) +
             " --session " + quote(session.string()) + " --out " + o + "-set --screenshot " + o + ".png",
         session.string() + ": decisions[0].layer: expected an integer"},
    };
    for (const auto& [args, error] : cases) {
        CAPTURE(args);
        const auto r = test::run_interp(args);
        CHECK(r.status == 1);
        CHECK(r.err == "interp: " + error + "\n");
        CHECK(r.out.empty());
        for (const char* suffix : {"", "-set", ".png"}) CHECK_FALSE(test::fs::exists(f.out.string() + suffix));
    }
    CHECK(test::read_file(session) == session_text);  // the session refused is not rewritten
}

TEST_CASE("cli: a neuron whose flat index disagrees with its layer and index is refused by every reader") {
    Files f;
    const auto cand = f.dir / "flat-cand.json", set = f.dir / "flat-set.json";
    edit(f.candidates, cand, [](auto& j) { j["neurons"][2]["flat"] = 12345; });
    edit(f.set, set, [](auto& j) { j["neurons"][2]["flat"] = 12345; });
    const auto neuron = [](const test::fs::path& p) {
        const auto n = interp::json_read_file(p.string())["neurons"][2];
        const int64_t layer = n["layer"], index = n["index"];
        return std::to_string(layer) + ":" + std::to_string(index) + " (layer * d_ff + index = " + std::to_string(layer * 128 + index) + ")";
    };
    f.expect_refused(cand, set, cand.string() + ": neurons[2].flat: 12345 is not neuron " + neuron(cand),
                     set.string() + ": neurons[2].flat: 12345 is not neuron " + neuron(set));
}

TEST_CASE("cli: a filter that keeps no candidate writes no set, and a set of no neurons is refused where it would steer") {
    Files f;
    // A person rejects every candidate: nothing to write, said in one line.
    const auto decisions = f.dir / "reject-all.json";
    nlohmann::ordered_json all = nlohmann::ordered_json::array();
    const auto candidates = interp::json_read_file(f.candidates.string());
    for (const auto& n : candidates["neurons"])
        all.push_back({{"layer", n["layer"]}, {"index", n["index"]}, {"decision", "reject"}, {"reason", "polysemantic"}});
    interp::json_write_file(decisions.string(), all);
    auto r = test::run_interp("filter -q " + quote(f.candidates.string()) + " --decisions " + quote(decisions.string()) + " --out " +
                              quote(f.out.string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + f.candidates.string() + ": no candidate was kept (" + std::to_string(all.size()) +
                       " rejected, 0 undecided), so no set is written: keep at least one\n");
    CHECK_FALSE(test::fs::exists(f.out));
    // --auto whose bars no candidate meets (as on random weights): the bars are named.
    const auto unsuggested = f.dir / "unsuggested.json";
    edit(f.candidates, unsuggested, [](auto& j) {
        for (auto& n : j["neurons"]) n["suggested"] = "reject";
    });
    r = test::run_interp("filter -q " + quote(unsuggested.string()) + " --auto --out " + quote(f.out.string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + unsuggested.string() + ": no candidate was kept (" + std::to_string(all.size()) +
                       " rejected, 0 undecided), so no set is written; --auto keeps purity >= 0.75 and cosine >= 0.5: keep at least one\n");
    CHECK_FALSE(test::fs::exists(f.out));
    // A decisions file of none decides nothing.
    const auto none = f.dir / "none.json";
    interp::json_write_file(none.string(), nlohmann::ordered_json::array());
    r = test::run_interp("filter -q " + quote(f.candidates.string()) + " --decisions " + quote(none.string()) + " --out " + quote(f.out.string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + none.string() + ": holds no decisions: decide some candidates, or add --auto\n");
    CHECK_FALSE(test::fs::exists(f.out));
    // A set emptied by hand steers nothing: refused before any forward pass.
    const auto empty = f.dir / "empty-set.json";
    edit(f.set, empty, [](auto& j) { j["neurons"] = nlohmann::ordered_json::array(); });
    r = test::run_interp("forward " + quote(f.model.string()) + " --ids 1,5 --set " + quote(empty.string()) + " --out " + quote(f.out.string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + empty.string() + ": the set holds no neurons, so there is nothing to steer or record\n");
    CHECK_FALSE(test::fs::exists(f.out));
    // Such a set, as filter wrote it before it refused to, reproduces as that refusal, not an error.
    const auto old_empty = f.dir / "old-empty-set.json";
    edit(f.set, old_empty, [&](auto& j) {
        j["neurons"] = nlohmann::ordered_json::array();
        j["parameters"]["automatic"] = false;
        j["manual_decisions"] = all;
    });
    r = test::run_interp("reproduce " + quote(old_empty.string()));
    CHECK(r.status == 1);
    CHECK(r.err.empty());
    CHECK(r.out.find("differs at neurons: the file's set has none, and filter now writes no empty set (") != std::string::npos);
}
