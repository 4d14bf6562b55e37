// interp synth through the real binary.
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"

TEST_CASE("cli: synth writes a checkpoint whose config records the plants") {
    test::TempDir dir;
    const auto m = dir / "m";
    auto r = test::run_interp("synth " + test::quote(m.string()) + " --layers 3 --d-model 32 --d-ff 48 --vocab 600"
                              " --heads 4 --kv-heads 2 --dtype f16 --seed 7 --plant up@2:5,down+lift@0:47");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.err.find("synth: wrote") != std::string::npos);
    auto config = nlohmann::json::parse(test::read_file(m / "config.json"));
    CHECK(config["num_key_value_heads"] == 2);
    CHECK(config["torch_dtype"] == "float16");
    const auto& plants = config["interp_synthetic"]["plants"];
    REQUIRE(plants.size() == 2);
    CHECK(plants[1]["words"] == nlohmann::json({"down", "lift"}));
    CHECK(plants[1]["flat"] == 47);
    CHECK(plants[0]["flat"] == 2 * 48 + 5);
}

TEST_CASE("cli: synth refuses bad options with one line and leaves nothing behind") {
    test::TempDir dir;
    const auto m = dir / "m";
    struct Case {
        const char* args;
        const char* message;
        int status;
    };
    const Case cases[] = {
        {"--plant up@9:0", "interp: synth: plant @9:0: layer out of range [0, 4)", 1},
        {"--plant up", "--plant: 'up' is not WORD[+WORD...]@LAYER:NEURON", 2},
        {"--plant up@3:x", "--plant: 'up@3:x' is not WORD[+WORD...]@LAYER:NEURON", 2},
        {"--vocab 100", "interp: synth: --vocab 100 is too small", 1},
        {"--dtype f64", "--dtype: f64 not in {", 2},
    };
    for (const auto& c : cases) {
        const std::string args = c.args;
        CAPTURE(args);
        auto r = test::run_interp("synth " + test::quote(m.string()) + " " + c.args);
        CHECK(r.status == c.status);
        CHECK(r.err.find(c.message) != std::string::npos);
        CHECK(test::fs::is_empty(dir.path()));
    }
}
