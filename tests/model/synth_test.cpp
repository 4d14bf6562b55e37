#include "src/model/synth.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "src/core/error.h"

using namespace interp;
using namespace interp::model;

using test::error_of;

TEST_CASE("synth: plant specs") {
    auto plants = synth_parse_plants("up@3:17,down@5:2,up+lift@6:0");
    REQUIRE(plants.size() == 3);
    CHECK(plants[0].words == std::vector<std::string>{"up"});
    CHECK(plants[0].layer == 3);
    CHECK(plants[0].index == 17);
    CHECK(plants[2].words == std::vector<std::string>{"up", "lift"});
    CHECK(synth_parse_plants("").empty());
    for (const char* bad : {"up", "up@3", "@3:1", "up@x:1", "up@3:1x", "up+@3:1"}) {
        const std::string spec = bad;
        CAPTURE(spec);
        CHECK(error_of([&] { synth_parse_plants(bad); }).find("--plant: '") == 0);
    }
}

TEST_CASE("synth: the same seed writes the same bytes, another seed other weights") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.plants = synth_parse_plants("up@1:1");
    test::synth(dir / "a", p);
    test::synth(dir / "b", p);
    CHECK(test::read_file(dir / "a" / "model.safetensors") == test::read_file(dir / "b" / "model.safetensors"));
    CHECK(test::read_file(dir / "a" / "tokenizer.model") == test::read_file(dir / "b" / "tokenizer.model"));
    CHECK(test::read_file(dir / "a" / "config.json") == test::read_file(dir / "b" / "config.json"));
    p.seed = 1;  // and the seed is what decides them
    test::synth(dir / "c", p);
    CHECK(test::read_file(dir / "a" / "model.safetensors") != test::read_file(dir / "c" / "model.safetensors"));
}

TEST_CASE("synth: the openvla-7b preset has OpenVLA's shapes") {
    SynthParams p = synth_preset("openvla-7b");
    CHECK(p.d_model == 4096);
    CHECK(p.d_ff == 11008);
    CHECK(p.layers == 32);
    CHECK(synth_vocab_rows(p) == 32064);
    CHECK(p.dtype == DType::BF16);
    CHECK(error_of([] { synth_preset("gpt-5"); }) == "synth: unknown preset 'gpt-5' (known: tiny, openvla-7b)");
}

TEST_CASE("synth: bad parameters are refused before anything is written") {
    test::TempDir dir;
    const auto out = dir / "m";
    SynthParams p = test::small_params();
    p.plants = synth_parse_plants("up@2:0");
    CHECK(error_of([&] { synth_write(out.string(), p, false); }) == "synth: plant @2:0: layer out of range [0, 2)");
    p.plants = synth_parse_plants("up@0:64");
    CHECK(error_of([&] { synth_write(out.string(), p, false); }) == "synth: plant @0:64: neuron out of range [0, 64)");
    p.plants = synth_parse_plants("qqqzzzqqq@0:1");
    CHECK(error_of([&] { synth_write(out.string(), p, false); }).find("--plant: 'qqqzzzqqq' is not a single piece") == 0);
    p.plants = synth_parse_plants("up@0:1,down@0:1");
    CHECK(error_of([&] { synth_write(out.string(), p, false); }) == "synth: neuron 0:1 is planted twice");
    p.plants.clear();
    p.n_heads = 5;
    CHECK(error_of([&] { synth_write(out.string(), p, false); }) == "synth: --d-model 32 is not a multiple of --heads 5");
    // Nothing half-written: neither the folder nor a temporary beside it.
    CHECK(test::fs::is_empty(dir.path()));
}

TEST_CASE("synth: an existing folder is kept unless replacing is asked for") {
    test::TempDir dir;
    const auto out = dir / "m";
    test::fs::create_directory(out);
    test::write_file(out / "notes.txt", "mine");
    SynthParams p = test::small_params();
    CHECK(error_of([&] { synth_write(out.string(), p, false); }) ==
          out.string() + ": exists and is not empty (pass --force to replace it)");
    CHECK(test::read_file(out / "notes.txt") == "mine");
    synth_write(out.string(), p, true);
    CHECK_FALSE(test::fs::exists(out / "notes.txt"));
    CHECK(test::fs::exists(out / "model.safetensors"));
    int entries = 0;
    for (const auto& e : test::fs::directory_iterator(dir.path())) entries += e.exists();
    CHECK(entries == 1);
}
