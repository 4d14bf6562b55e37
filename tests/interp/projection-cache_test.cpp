#include "interp/projection-cache.h"

#include <csignal>
#include <cstring>
#include <map>
#include <sys/stat.h>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "src/core/gemm-bf16.h"

using namespace interp;
using namespace interp::model;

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

TEST_CASE("projection cache: project's summary names the kernel, what the CPU has and why it was chosen") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.dtype = DType::BF16;
    test::synth(dir / "m", p);
    const auto summary = [&](const std::string& args) {
        const auto r = test::run_interp("project " + test::quote((dir / "m").string()) + " --out " +
                                        test::quote((dir / "c.safetensors").string()) + " " + args);
        REQUIRE_MESSAGE(r.status == 0, r.err);
        return r.err.substr(0, r.err.find('\n'));
    };
    const std::string f32 = summary("--kernel f32");
    CHECK(f32.find("project: kernel f32 (OpenBLAS sgemm, ") == 0);
    CHECK(f32.find("--kernel f32 asked for; BF16 down_proj, BF16 lm_head.weight converted a tile at a time") != std::string::npos);
    const std::string automatic = summary("");
    if (gemm_bf16_available()) {
        CHECK(automatic.find("project: kernel bf16 (vdpbf16ps): AVX512-BF16 found; BF16 down_proj, BF16 lm_head.weight read in place") == 0);
    } else {
        CHECK(automatic.find("project: kernel f32 (OpenBLAS sgemm, ") == 0);
        CHECK(automatic.find("this CPU lacks AVX512-BF16") != std::string::npos);
    }
    CHECK(summary("--quiet").empty());
}

TEST_CASE("projection cache: a layer range keeps flat-index rows, checked by the numpy oracle") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layers = 4;
    p.plants = synth_parse_plants("down@2:9,right@3:0,up@0:1");
    test::synth(dir / "m", p);
    project_cli(dir / "m", dir / "c.safetensors", "--layers 2-3 --store-sem f16 --k 8");
    const nlohmann::json j = test::check_projection_against_oracle(dir / "c.safetensors", dir / "m", 1e-3);
    CHECK(j["metadata"]["layer_begin"] == "2");
    CHECK(j["metadata"]["layer_end"] == "4");
    CHECK(j["metadata"]["k"] == "8");
    CHECK(j["rows_checked"] == 128);
    CHECK(j["shapes"]["topk_ids"] == nlohmann::json({128, 8}));
    CHECK(j["shapes"]["sem"] == nlohmann::json({128, 32}));
    CHECK(j["prob_sums_max"].get<double>() <= 1.0 + 1e-6);
    REQUIRE(j["planted"].size() == 2);  // up@0:1 lies outside the range
    for (const auto& planted : j["planted"]) {
        CHECK(planted["top"] == planted["tokens"][0]);
        CHECK(planted["mass"].get<double>() > 0.9);
    }
}

namespace {

// What identifies a file on disk: a rewrite through an atomic rename changes the inode.
struct FileIdentity {
    ino_t inode = 0;
    int64_t mtime_ns = 0;
    std::string bytes;
    bool operator==(const FileIdentity&) const = default;
};

FileIdentity identity_of(const test::fs::path& path) {
    struct stat st {};
    REQUIRE(::stat(path.c_str(), &st) == 0);
    return {st.st_ino, int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec, test::read_file(path)};
}

std::map<std::string, FileIdentity> parts_of(const test::fs::path& parts) {
    std::map<std::string, FileIdentity> found;
    for (const auto& e : test::fs::directory_iterator(parts)) found[e.path().filename().string()] = identity_of(e.path());
    return found;
}

}  // namespace

TEST_CASE("projection cache: killed between layers and mid-write, --resume reuses the finished layers untouched") {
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
                                " --kernel f32 --out " + test::quote(out.string());
    // Start a run and SIGKILL it once its second layer is saved; it must still be running then
    // (status 137). The wait is bounded, so a run that fails early cannot hang the test.
    auto killed = test::run("(" + command + " & pid=$!; for i in $(seq 6000); do [ -e " +
                            test::quote((parts / "layer-00001.safetensors").string()) +
                            " ] && break; sleep 0.01; done; kill -9 $pid; wait $pid; echo \"status $?\")");
    CHECK(killed.out == "status 137\n");
    CHECK_FALSE(test::fs::exists(out));
    const std::map<std::string, FileIdentity> finished = parts_of(parts);
    const int done = static_cast<int>(finished.size());
    REQUIRE(finished.count("layer-00000.safetensors") == 1);
    REQUIRE(finished.count("layer-00001.safetensors") == 1);
    REQUIRE(done < 6);  // the kill came before the last layer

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
    CHECK(parts_of(parts) == finished);

    // Resume under a file-size limit that each part (0.7 MB) fits under and the whole cache
    // (4.1 MB) does not: the kernel stops the run with SIGXFSZ in the middle of writing the cache.
    auto cut = test::run("prlimit --fsize=2000000 " + command + " --resume");
    CHECK(cut.status == 128 + SIGXFSZ);
    CHECK(cut.err.find("project: resuming, " + std::to_string(done) + " of 6 layers already done") != std::string::npos);
    CHECK_FALSE(test::fs::exists(out));
    const std::string temp = out.string() + ".tmp-";  // the torn write, left behind as AtomicFile documents
    bool torn = false;
    for (const auto& e : test::fs::directory_iterator(dir.path()))
        if (e.path().string().rfind(temp, 0) == 0) torn = e.file_size() == 2000000;
    CHECK(torn);
    // The layers finished before the first kill were reused, not recomputed: same inode, time, bytes.
    const std::map<std::string, FileIdentity> all = parts_of(parts);
    CHECK(all.size() == 6);
    for (const auto& [name, id] : finished) {
        CAPTURE(name);
        REQUIRE(all.count(name) == 1);
        CHECK(all.at(name) == id);
    }

    auto resumed = test::run(command + " --resume");
    REQUIRE_MESSAGE(resumed.status == 0, resumed.err);
    CHECK(resumed.err.find("project: resuming, 6 of 6 layers already done") != std::string::npos);
    CHECK_FALSE(test::fs::exists(parts));
    CHECK(test::content_of(out) == test::content_of(dir / "whole.safetensors"));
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
