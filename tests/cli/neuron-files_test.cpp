// A malformed or foreign neuron file meets the same reader whichever command opens it: filter,
// report, ui and forward each print the same one line naming the file and the field, exit 1, and
// write nothing.
#include <doctest/doctest.h>

#include "core/json-file.h"
#include "helpers.h"
#include "interp/motion-fixture.h"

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
    const std::string tail = ": made for another model (fingerprint xxh3:0000; " + f.model.string() + " is " + fp + ")";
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
    edit(f.set, missing, [](auto& j) { j["neurons"][0]["index"] = 128; });
    const auto r = test::run_interp("forward " + quote(f.model.string()) + " --ids 1,5 --set " + quote(missing.string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + missing.string() + ": neuron " + std::to_string(interp::json_read_file(missing.string())["neurons"][0]["layer"].get<int>()) +
                       ":128 does not exist in " + f.model.string() + " (8 layers of 128 neurons)\n");
}
