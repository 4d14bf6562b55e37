// interp forward through the binary.
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "src/core/safetensors.h"
#include "src/model/checkpoint.h"

TEST_CASE("cli: forward writes every position's logits and the recorded activations of a set") {
    test::TempDir dir;
    auto p = test::small_params();
    p.plants = interp::model::synth_parse_plants("up@1:17");
    test::synth(dir / "m", p);
    const std::string fingerprint = interp::model::Checkpoint((dir / "m").string()).fingerprint();
    const auto set = dir / "set.json", other = dir / "other.json", out = dir / "out.safetensors";
    auto neurons = nlohmann::json::array({{{"layer", 1}, {"index", 17}, {"cosine", 1.0}}});
    test::write_file(set, nlohmann::json({{"schema", "interp.neuron_set/1"}, {"model", {{"fingerprint", fingerprint}}},
                                          {"neurons", neurons}}).dump());
    test::write_file(other, nlohmann::json({{"schema", "interp.neuron_set/1"}, {"model", {{"fingerprint", "xxh3:0"}}},
                                            {"neurons", neurons}}).dump());
    const std::string model = test::quote((dir / "m").string());

    auto r = test::run_interp("forward " + model + " --ids 1,40,41 --set " + test::quote(set.string()) +
                              " --alpha 0.05 --record --generate 3 --out " + test::quote(out.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("3 positions, hook replace alpha 0.05 on 1 neurons") != std::string::npos);
    CHECK(r.out.find("greedy continuation: ") != std::string::npos);
    interp::SafetensorsFile f(out.string());
    REQUIRE(f.find("logits"));
    CHECK(f.find("logits")->shape == std::vector<int64_t>{3, 512});
    CHECK(f.find("recorded")->shape == std::vector<int64_t>{1});
    CHECK(f.metadata().at("schema") == "interp.forward/1");

    r = test::run_interp("forward " + model + " --text 'move up'");
    CHECK(r.status == 0);

    struct Case {
        std::string args, message;
        int status;
    };
    for (const Case& c : std::vector<Case>{
             {"--ids 1,512", "interp: forward: token id 512 outside the vocabulary [0, 512)\n", 1},
             {"--ids 1 --set " + test::quote(other.string()), "other.json: made for another model", 1},
             {"--ids 1,x", "--ids: 'x' is not an integer", 2},
             {"--ids 1 --record", "--record: needs --set", 2},
             {"", "forward: give --ids or --text", 2},
         }) {
        CAPTURE(c.args);
        r = test::run_interp("forward " + model + " " + c.args);
        CHECK(r.status == c.status);
        CHECK(test::line_count(r.err) == 1);
        if (c.status == 2) CHECK(r.err.find("(interp forward --help lists the options)") != std::string::npos);
        CHECK(r.err.find(c.message) != std::string::npos);
    }
}
