// interp index build / recall / query through the binary.
#include <doctest/doctest.h>

#include "cli/index-files.h"
#include "helpers.h"

TEST_CASE("cli: index build, recall and query on a projected synthetic model") {
    test::TempDir dir;
    auto p = test::small_params();
    p.layers = 4;
    p.d_model = 64;
    p.d_ff = 256;
    p.plants = interp::model::synth_parse_plants("up@3:9");
    test::synth(dir / "m", p);
    const std::string model = test::quote((dir / "m").string()), cache = test::quote((dir / "c.safetensors").string());
    REQUIRE(test::run_interp("project " + model + " --quiet --out " + cache).status == 0);
    const std::string common = " --cache " + cache + " --model " + model;

    auto r = test::run_interp("index query" + common + " --neuron 3:9");
    CHECK(r.status == 1);
    CHECK(r.err.find("no index here (build one with interp index build)") != std::string::npos);

    r = test::run_interp("index build" + common + " --sketch-dim 32");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::fs::exists(dir / "c.safetensors.index.hnsw"));
    CHECK(test::fs::exists(dir / "c.safetensors.index.json"));

    r = test::run_interp("index recall" + common + " --queries 20");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("recall@k") != std::string::npos);
    CHECK(r.out.find("neurons") != std::string::npos);

    r = test::run_interp("index query" + common + " --token up --k 3");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("\n   1     3       9") != std::string::npos);  // the planted neuron first

    // Counts of nothing are bad usage; a graph of one link per node is refused naming the options.
    for (const std::string& bad : {"index query" + common + " --token up --k 0", "index query" + common + " --token up --k -3",
                                   "index recall" + common + " --queries 0", "index recall" + common + " --k 0"}) {
        CAPTURE(bad);
        r = test::run_interp(bad);
        CHECK(r.status == 2);
        CHECK(test::line_count(r.err) == 1);
    }
    r = test::run_interp("index build" + common + " --M 1");
    CHECK(r.status == 1);
    CHECK(r.err.find("--sketch-dim and --M must be at least 2 and --ef-construction at least 1 (") != std::string::npos);

    // Re-projecting changes the cache: the old index is stale and refused.
    REQUIRE(test::run_interp("project " + model + " --quiet --k 10 --out " + cache).status == 0);
    r = test::run_interp("index query" + common + " --neuron 3:9");
    CHECK(r.status == 1);
    CHECK(r.err.find("stale") != std::string::npos);
}

TEST_CASE("cli: index build writes the same token tables for any --threads, and the same files twice at --threads 1") {
    for (const char* dtype : {"f32", "bf16"}) {
        CAPTURE(dtype);
        test::TempDir dir;
        test::synth(dir / "m", {.layers = 3,
                                .d_model = 64,
                                .d_ff = 256,
                                .vocab = 1024,
                                .dtype = std::string(dtype) == "bf16" ? interp::DType::BF16 : interp::DType::F32,
                                .plants = {},
                                .quiet = true});
        const std::string model = test::quote((dir / "m").string());
        REQUIRE(test::run_interp("project " + model + " --quiet --out " + test::quote((dir / "c").string())).status == 0);
        auto build = [&](const std::string& name, int threads) {
            const std::string cache = test::cache_copy(dir / "c", name);
            const auto r = test::run_interp("index build --cache " + test::quote(cache) + " --model " + model +
                                            " --sketch-dim 32 --threads " + std::to_string(threads));
            REQUIRE_MESSAGE(r.status == 0, r.err);
            return test::index_files(cache);
        };
        const test::IndexFiles one = build("one", 1), again = build("again", 1), two = build("two", 2);
        CHECK(one.tokens == two.tokens);  // the graph at 2 threads depends on timing
        CHECK(one.graph == again.graph);
        CHECK(one.tokens == again.tokens);
        CHECK(one.meta == again.meta);
    }
}
