#include "interp/projection-cache.h"

#include <cstring>
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"

using namespace interp;

namespace {

std::string project_cli(const test::fs::path& model, const test::fs::path& out, const std::string& args = "") {
    auto r = test::run_interp("project " + test::quote(model.string()) + " --out " + test::quote(out.string()) +
                              " --quiet " + args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return r.err;
}

}  // namespace

TEST_CASE("projection cache: the CLI's file holds each layer's projection, row for row") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layers = 3;
    p.dtype = DType::BF16;
    p.plants = synth_parse_plants("up@2:5,left@1:60");
    test::synth(dir / "m", p);
    project_cli(dir / "m", dir / "c.safetensors", "--store-sem f32");
    Checkpoint ck((dir / "m").string());
    ProjectionCache cache((dir / "c.safetensors").string());
    cache.check_model(ck);
    CHECK(cache.k() == 20);
    CHECK(cache.rows() == 3 * 64);
    CHECK(cache.layer_begin() == 0);
    CHECK(cache.layer_end() == 3);
    CHECK(cache.has_sem());
    CHECK(cache.metadata().at("schema") == "interp.projection/1");
    ProjectionOptions o;
    o.keep_sem = true;
    std::vector<float> sem(32);
    for (int64_t l = 0; l < 3; ++l) {
        const LayerProjection r = project_layer(ck, l, o);
        for (int64_t i = 0; i < 64; ++i) {
            const int64_t row = l * 64 + i;
            for (int j = 0; j < 20; ++j) {
                REQUIRE(cache.topk_id(row, j) == r.topk_ids[i * 20 + j]);
                REQUIRE(cache.topk_prob(row, j) == r.topk_probs[i * 20 + j]);
            }
            REQUIRE(cache.lse(row) == r.lse[i]);
            REQUIRE(cache.sem_norm(row) == r.sem_norm[i]);
            cache.sem_row(row, sem.data());
            REQUIRE(std::memcmp(sem.data(), r.sem.data() + i * 32, 32 * sizeof(float)) == 0);
        }
    }
    CHECK(cache.topk_id(2 * 64 + 5, 0) == *ck.tokenizer().find_word("up"));
    CHECK(cache.topk_id(1 * 64 + 60, 0) == *ck.tokenizer().find_word("left"));
}

TEST_CASE("projection cache: numpy reads it, and a layer range keeps flat-index rows") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layers = 4;
    p.plants = synth_parse_plants("down@2:9,right@3:0");
    test::synth(dir / "m", p);
    project_cli(dir / "m", dir / "c.safetensors", "--layers 2-3 --store-sem f16 --k 8");
    auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/interp/read_cache.py") + " " +
                       test::quote((dir / "c.safetensors").string()) + " " + test::quote((dir / "m").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    auto j = nlohmann::json::parse(r.out);
    CHECK(j["metadata"]["layer_begin"] == "2");
    CHECK(j["metadata"]["k"] == "8");
    CHECK(j["shapes"]["topk_ids"] == nlohmann::json({128, 8}));
    CHECK(j["shapes"]["sem"] == nlohmann::json({128, 32}));
    CHECK(j["prob_sums_max"].get<double>() <= 1.0 + 1e-6);
    for (const auto& planted : j["planted"]) {
        CHECK(planted["top"] == planted["expected"]);
        CHECK(planted["p"].get<double>() > 0.9);
    }
}

TEST_CASE("projection cache: killed mid-run, --resume gives a bit-identical file") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layers = 6;
    p.d_model = 512;
    p.n_heads = 8;
    p.d_ff = 4096;
    p.vocab = 8000;  // 0.2 s or so per layer on the f32 path: long enough to be killed between layers
    test::synth(dir / "m", p);
    project_cli(dir / "m", dir / "whole.safetensors", "--kernel f32");

    const auto out = dir / "resumed.safetensors";
    const auto parts = dir / "resumed.safetensors.parts";
    const std::string command = test::quote(INTERP_BINARY) + " project " + test::quote((dir / "m").string()) +
                                " --kernel f32 --quiet --out " + test::quote(out.string());
    // Start a run and SIGKILL it once its second layer is saved.
    // (The wait is bounded, so a run that fails early cannot hang the test.)
    auto killed = test::run("(" + command + " & pid=$!; for i in $(seq 6000); do [ -e " +
                            test::quote((parts / "layer-00001.safetensors").string()) +
                            " ] && break; sleep 0.01; done; kill -9 $pid; wait $pid; echo killed)");
    CHECK(killed.out.find("killed") != std::string::npos);
    CHECK_FALSE(test::fs::exists(out));
    REQUIRE(test::fs::exists(parts / "layer-00000.safetensors"));

    // Without --resume the leftovers are not silently overwritten.
    auto again = test::run(command);
    CHECK(again.status == 1);
    CHECK(again.err.find(parts.string() + ": holds layers of an interrupted run; pass --resume") != std::string::npos);
    // Parts from another model are refused.
    SynthParams other = p;
    other.seed = 5;
    test::synth(dir / "other", other);
    auto wrong = test::run(test::quote(INTERP_BINARY) + " project " + test::quote((dir / "other").string()) +
                           " --kernel f32 --quiet --resume --out " + test::quote(out.string()));
    CHECK(wrong.status == 1);
    CHECK(wrong.err.find("layer-00000.safetensors: made for another model") != std::string::npos);
    // Other options are refused too.
    auto options = test::run(command + " --resume --k 5");
    CHECK(options.status == 1);
    CHECK(options.err.find("made with other options") != std::string::npos);

    auto resumed = test::run(command + " --resume");
    REQUIRE_MESSAGE(resumed.status == 0, resumed.err);
    CHECK_FALSE(test::fs::exists(parts));
    CHECK(test::read_file(out) == test::read_file(dir / "whole.safetensors"));
}

TEST_CASE("projection cache: bad input is refused with one line") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    test::synth(dir / "a", p);
    p.seed = 3;
    test::synth(dir / "b", p);
    project_cli(dir / "a", dir / "a.safetensors");
    Checkpoint b((dir / "b").string());
    ProjectionCache cache((dir / "a.safetensors").string());
    CHECK(test::error_of([&] { cache.check_model(b); }).find((dir / "a.safetensors").string() + ": computed from another model") == 0);
    CHECK(test::error_of([&] { ProjectionCache((dir / "a" / "model.safetensors").string()); })
              .find(": not a projection cache (no 'schema' in its metadata)") != std::string::npos);
    for (const char* layers : {"--layers 5", "--layers 1-0", "--layers x"}) {
        auto r = test::run_interp("project " + test::quote((dir / "a").string()) + " --out " +
                                  test::quote((dir / "x.safetensors").string()) + " " + layers);
        CHECK(r.status == (layers == std::string("--layers 5") ? 1 : 2));  // bad input; bad usage (cli/args_test.cpp)
        CHECK(r.err.find("--layers") != std::string::npos);
        CHECK_FALSE(test::fs::exists(dir / "x.safetensors"));
    }
}
