// The command-line values several subcommands share (src/cli/args.h): sizes WIDTHxHEIGHT, neurons
// LAYER:NEURON, ranges A-B, integer lists. A malformed one is bad usage everywhere: exit status 2,
// the option named, nothing written; a well-formed value the model cannot serve is bad input (1).
#include <doctest/doctest.h>

#include "helpers.h"
#include "vla/policy-fixture.h"

namespace {

struct Usage {
    std::string args, message;
};

void check_usage_errors(const std::vector<Usage>& cases, const test::TempDir& dir) {
    for (const Usage& c : cases) {
        CAPTURE(c.args);
        const auto r = test::run_interp(c.args);
        CHECK(r.status == 2);
        CHECK(test::usage_message(r.err).rfind(c.message, 0) == 0);
        CHECK(r.out.empty());
        CHECK_FALSE(test::fs::exists(dir / "out"));
    }
}

}  // namespace

TEST_CASE("cli.args: malformed sizes, neurons, ranges and ids exit 2 in every subcommand that takes them") {
    test::TempDir dir;
    auto p = test::small_params();
    p.plants = interp::model::synth_parse_plants("up@1:9");
    test::synth(dir / "m", p);
    const std::string model = test::quote((dir / "m").string()), cache = test::quote((dir / "c.safetensors").string());
    REQUIRE(test::run_interp("project " + model + " --quiet --out " + cache).status == 0);
    REQUIRE(test::run_interp("index build --cache " + cache + " --model " + model + " --sketch-dim 16").status == 0);
    const std::string out = test::quote((dir / "out").string());

    check_usage_errors(
        {
            {"ui --headless --model " + model + " --cache " + cache + " --size 12", "--size: '12' is not WIDTHxHEIGHT"},
            {"ui --headless --model " + model + " --cache " + cache + " --size 0x600", "--size: '0x600' is not WIDTHxHEIGHT"},
            {"ui --headless --model " + model + " --cache " + cache + " --size 800x600x", "--size: '800x600x' is not WIDTHxHEIGHT"},
            {"sim --suite goal --task 0 --seed 0 --frames " + out + " --size 12", "--size: '12' is not WIDTHxHEIGHT"},
            {"sim --suite goal --task 0 --seed 0 --frames " + out + " --size 160x-120", "--size: '160x-120' is not WIDTHxHEIGHT"},
            {"project " + model + " --out " + out + " --layers x", "--layers: 'x' is not A-B"},
            {"project " + model + " --out " + out + " --layers 1-0", "--layers: '1-0' is not A-B"},
            {"project " + model + " --out " + out + " --layers 0-", "--layers: '0-' is not A-B"},
            {"index query --cache " + cache + " --model " + model + " --neuron 1.9", "--neuron: '1.9' is not LAYER:NEURON"},
            {"index query --cache " + cache + " --model " + model + " --neuron 1:9x", "--neuron: '1:9x' is not LAYER:NEURON"},
            {"forward " + model + " --ids 1,x --out " + out, "--ids: 'x' is not an integer"},
            {"forward " + model + " --ids 1,,2 --out " + out, "--ids: '' is not an integer"},
            {"synth " + out + " --plant up@1", "--plant: 'up@1' is not WORD[+WORD...]@LAYER:NEURON"},
        },
        dir);

    // Well-formed values parse alike everywhere: L9:117 is 9:117.
    auto r = test::run_interp("index query --cache " + cache + " --model " + model + " --neuron L1:9 --k 1");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("\n   1     1       9 ") != std::string::npos);  // the neuron is its own nearest
    // A well-formed range the model does not have is bad input, not bad usage.
    r = test::run_interp("project " + model + " --out " + out + " --layers 5");
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK_FALSE(test::fs::exists(dir / "out"));
}

TEST_CASE("cli.args: an output in a missing folder, a file's path that is a folder, or a folder's that is a file is bad usage before any work") {
    test::TempDir dir;
    const std::string policy = test::tiny_policy(), set = (dir / "set.json").string();
    test::write_neuron_set(set, policy, {{0, 3}});
    const std::string missing = (dir / "nowhere" / "e.json").string(), folder = dir.path().string();
    test::write_file(dir / "a-file", "x");
    const std::string file = (dir / "a-file").string();
    const std::string evidence = "evidence -q --policy " + test::quote(policy) + " --set " + test::quote(set) + " --seeds 0-1 --out ";
    check_usage_errors(
        {
            {evidence + test::quote(missing), "--out: '" + missing + "': the folder " + (dir / "nowhere").string() + " does not exist"},
            {evidence + test::quote(folder), "--out: '" + folder + "' is a folder: give a file's path"},
            {"sim --suite goal --task 0 --seed 0 --frames " + test::quote(file), "--frames: '" + file + "' is a file: give a folder's path"},
            {"synth " + test::quote((dir / "nowhere" / "m").string()), "OUT_DIR: '"},
        },
        dir);
    CHECK_FALSE(test::fs::exists(dir / "nowhere"));

    // A folder named with a trailing slash is that folder.
    const auto r = test::run_interp("sim --suite goal --task 0 --seed 0 --frames " + test::quote((dir / "frames").string() + "/"));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::fs::exists(dir / "frames" / "contact_sheet.png"));
}
