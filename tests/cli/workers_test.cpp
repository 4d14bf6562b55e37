// Work that runs on worker threads or on other MPI ranks fails as it fails on one thread: the
// command's one error line and exit status 1, never std::terminate (exit 134) or a second line.
// Each command here meets a fault only its workers see: the scripted expert's episode in a suite
// whose drawer lost its handle (sim), a value vector holding NaN (project), a projection cache
// naming a token outside the vocabulary in its last rows (index build's posting lists, on whichever
// rank holds them), a scene whose MuJoCo stack is just big enough to load but not to simulate its
// contacts (eval and train-rl, whose learned policy needs no handle), and train-policy's
// demonstrations in the handleless suite (threads only: train-policy runs as one rank). Every one of them spreads
// work through parallel_for (core/threads_test.cpp; a controller failing mid-episode:
// steer/runner_test.cpp).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <functional>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "vla/policy-fixture.h"

using test::quote;
using test::run_interp;

namespace {

// The goal suite in `dir` with its drawer's handle renamed: the expert fails each drawer task as it
// starts.
std::string broken_suite(const test::TempDir& dir) {
    for (const auto& entry : test::fs::directory_iterator(INTERP_TESTS_DIR "/../src/sim/assets"))
        test::fs::copy_file(entry.path(), dir / entry.path().filename().string());
    test::fs::copy_file(INTERP_TESTS_DIR "/../src/sim/suites/goal.json", dir / "goal.json");
    std::string drawer = test::read_file(dir / "drawer.xml");
    for (size_t at; (at = drawer.find("drawer_handle")) != std::string::npos;) drawer.replace(at, 13, "drawer_knob");
    test::write_file(dir / "drawer.xml", drawer);
    return (dir / "goal.json").string();
}

// The goal suite in `dir` with the smallest MuJoCo stack (<size nstack>, in steps of 250) its scene
// loads with: the first contacts of an episode overflow it.
std::string starved_suite(const test::TempDir& dir) {
    broken_suite(dir);
    test::fs::copy_file(INTERP_TESTS_DIR "/../src/sim/assets/drawer.xml", dir / "drawer.xml", test::fs::copy_options::overwrite_existing);
    const std::string scene = test::read_file(dir / "goal.xml"), suite = (dir / "goal.json").string();
    const size_t root = scene.find('>', scene.find("<mujoco")) + 1;
    for (int nstack = 1000; nstack <= 50000; nstack += 250) {
        test::write_file(dir / "goal.xml", scene.substr(0, root) + "\n  <size nstack=\"" + std::to_string(nstack) + "\"/>" + scene.substr(root));
        if (run_interp("sim --suite-file " + quote(suite) + " --list").status == 0) return suite;
    }
    FAIL("no <size nstack> up to 50000 loads the goal scene");
    return suite;
}

// Overwrites element `index` of tensor `name` in a one-file safetensors checkpoint or cache.
template <typename T>
void poke(const test::fs::path& file, const std::string& name, int64_t index, T value) {
    std::string bytes = test::read_file(file);
    uint64_t header = 0;
    std::memcpy(&header, bytes.data(), 8);
    const nlohmann::json h = nlohmann::json::parse(bytes.substr(8, header));
    const int64_t begin = h.at(name).at("data_offsets")[0].get<int64_t>();
    std::memcpy(bytes.data() + 8 + header + begin + index * sizeof(T), &value, sizeof(T));
    test::write_file(file, bytes);
}

// The command fails with `expected` in its one line and exit 1 on 1 and 2 threads, and under
// mpirun -n 2 where the build has MPI; `before` runs before each run.
void fails_the_same_everywhere(const std::string& args, const std::string& expected, const std::function<void()>& before = {}) {
    for (const char* threads : {" --threads 1", " --threads 2"}) {
        CAPTURE(threads);
        if (before) before();
        const auto r = run_interp(args + threads);
        CHECK_MESSAGE(r.status == 1, r.out, r.err);  // not 134: std::terminate on a worker thread
        CHECK_MESSAGE(r.err.find(expected) != std::string::npos, r.err);
        CHECK(test::interp_lines(r.err) == 1);
    }
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev): the mpirun -n 2 run did not happen");
    if (before) before();
    const auto r = test::run_interp_mpi(2, args + " --threads 2");
    CHECK(r.status == 1);
    CHECK_MESSAGE(r.err.find(expected) != std::string::npos, r.err);
    CHECK(test::interp_lines(r.err) == 1);
}

}  // namespace

TEST_CASE("workers: the expert's episodes failing on a worker thread or rank are one line and exit 1 (sim)") {
    test::TempDir dir;
    const std::string suite = broken_suite(dir);
    fails_the_same_everywhere("sim --suite-file " + quote(suite) + " --task 0 --seeds 0-3",
                              (dir / "goal.xml").string() + ": drawer 'drawer' has no geom 'drawer_handle'");
}

TEST_CASE("workers: train-policy's demonstrations failing on a worker thread are one line and exit 1, and write nothing") {
    test::TempDir dir;
    const std::string suite = broken_suite(dir);
    const auto out = dir / "policy";
    for (const char* threads : {" --threads 1", " --threads 2"}) {
        CAPTURE(threads);
        const auto r = run_interp("train-policy --suites " + quote(suite) + " --episodes 4 --steps 1 -q --out " + quote(out.string()) + threads);
        CHECK_MESSAGE(r.status == 1, r.out, r.err);
        CHECK_MESSAGE(r.err.find((dir / "goal.xml").string() + ": drawer 'drawer' has no geom 'drawer_handle'") != std::string::npos, r.err);
        CHECK(test::interp_lines(r.err) == 1);
        CHECK_FALSE(test::fs::exists(out));
    }
}

TEST_CASE("workers: eval's and train-rl's episodes failing in the simulation on a worker thread or rank are one line and exit 1") {
    test::TempDir dir;
    const std::string suite = starved_suite(dir), set = (dir / "set.json").string();
    test::write_neuron_set(set, INTERP_TESTS_DIR "/../models/minivla", {{1, 10}, {2, 300}});
    const std::string expected = (dir / "goal.xml").string() + ": MuJoCo: Stack overflow while simulating (raise <size nstack=";
    const std::string policy = " --policy " + quote(INTERP_TESTS_DIR "/../models/minivla") + " --set " + quote(set) + " --concept height";
    fails_the_same_everywhere("eval" + policy + " --controller static:5 --suite-file " + quote(suite) + " --task 0 --seeds 0-3 -q", expected);
    fails_the_same_everywhere("train-rl" + policy + " --suite-file " + quote(suite) + " --task each --iterations 1 --episodes 2 "
                              "--warm-episodes 2 --out " + quote((dir / "rl.json").string()),
                              expected);
    CHECK_FALSE(test::fs::exists(dir / "rl-open_drawer.json"));
}

TEST_CASE("workers: project refuses a value vector holding NaN in one line, on any thread count and rank count") {
    test::TempDir dir;
    const auto model = dir / "model";
    test::synth(model, test::small_params());
    // Neuron 1:37, in the third block of 16 of its layer: down_proj [d_model, d_ff], row 5.
    poke(model / "model.safetensors", "model.layers.1.mlp.down_proj.weight", 5 * 64 + 37, std::nanf(""));
    // The layers before the fault are kept as parts to resume from (README, project): remove them
    // so that each run meets the fault afresh.
    const auto cache = dir / "cache.safetensors";
    fails_the_same_everywhere("project " + quote(model.string()) + " -q --out " + quote(cache.string()),
                              "neuron 1:37 projects to non-finite logits", [&] { test::fs::remove_all(cache.string() + ".parts"); });
    CHECK_FALSE(test::fs::exists(cache));
}

TEST_CASE("workers: index build refuses a cache naming a token outside the vocabulary, on any rank count") {
    test::TempDir dir;
    const auto model = dir / "model", cache = dir / "c.safetensors";
    interp::model::SynthParams p = test::small_params();  // 2 layers, 512 pieces
    p.d_ff = 4096;  // 8192 rows: two blocks of the posting lists (4096 rows each), one per rank
    test::synth(model, p);
    REQUIRE(run_interp("project " + quote(model.string()) + " --quiet --k 5 --out " + quote(cache.string())).status == 0);
    // The last neuron's third top token: in the second block, rank 1's share under mpirun -n 2.
    poke(cache, "topk_ids", 8192 * 5 - 3, int32_t{999999});
    fails_the_same_everywhere("index build --cache " + quote(cache.string()) + " --model " + quote(model.string()) + " --sketch-dim 32",
                              "holds token 999999, outside the vocabulary [0, 512)");
    CHECK_FALSE(test::fs::exists(dir / "c.safetensors.index.json"));
}
