// The binary as N ranks under mpirun (src/dist): project, eval, sim and train-rl --task each write
// the bytes one process writes; a projection whose rank was killed resumes, with any number of
// ranks, to the same cache; an error is printed once, with the exit status every rank agrees on.
// Skipped when this build has no MPI.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "vla/policy-fixture.h"
#include "src/core/threads.h"
#include "src/dist/cluster.h"

using test::quote;
using test::run_interp;
using test::run_interp_mpi;

namespace {

const std::string kModel = INTERP_TESTS_DIR "/../models/minivla";

int count_of(const std::string& text, const std::string& what) {
    int n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

// The same output: the bytes without the provenance, which names the command and its ranks.
bool same_bytes(const std::filesystem::path& a, const std::filesystem::path& b) { return test::content_of(a) == test::content_of(b); }

// A checkpoint whose projection takes a few seconds on 2 ranks: 8 layers of 4096 neurons, two
// pieces of 2048 each, so that a layer is put together from pieces of different ranks.
void synth_slow(const std::filesystem::path& dir) {
    interp::model::SynthParams p = test::small_params();
    p.layers = 8;
    p.d_model = 128;
    p.d_ff = 4096;
    p.vocab = 4000;
    test::synth(dir, p);
}

}  // namespace

TEST_CASE("dist: mpirun -n 2 interp project writes the one-process cache byte for byte, and resumes after a killed rank") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev)");
    test::TempDir tmp;
    const auto model = tmp / "model";
    synth_slow(model);
    const auto one = tmp / "one.safetensors", two = tmp / "two.safetensors", resumed = tmp / "resumed.safetensors";
    auto r = run_interp("project " + quote(model.string()) + " --threads 2 -q --out " + quote(one.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp_mpi(2, "project " + quote(model.string()) + " --threads 1 -q --out " + quote(two.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(same_bytes(one, two));

    // Kill rank 1 once rank 0 has written its first part; mpirun then ends the job.
    const auto parts = resumed.string() + ".parts";
    const std::string script =
        test::mpirun_command(2) + " " + quote(INTERP_BINARY) + " project " + quote(model.string()) + " --threads 1 -q --out " +
        quote(resumed.string()) + " & job=$!; "
        "for i in $(seq 1 1500); do ls " + quote(parts) + "/*.safetensors >/dev/null 2>&1 && break; sleep 0.02; done; "
        "for p in $(pgrep -f -- " + quote(resumed.string()) + "); do "
        "  tr '\\0' '\\n' < /proc/$p/environ 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=1 && kill -9 $p && echo killed; done; "
        "wait $job";
    r = test::run("bash -c " + quote(script));
    INFO("no rank 1 to kill: ", r.out, r.err);
    REQUIRE(r.out.find("killed") != std::string::npos);
    CHECK(!std::filesystem::exists(resumed));  // no cache from a job that died
    int done = 0;
    for (const auto& e : std::filesystem::directory_iterator(parts)) done += e.path().extension() == ".safetensors";
    CAPTURE(done);
    CHECK(done >= 1);
    CHECK(done < 8);
    r = run_interp_mpi(2, "project " + quote(model.string()) + " --threads 1 -q --resume --out " + quote(resumed.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(same_bytes(one, resumed));
    CHECK(!std::filesystem::exists(parts));
}

TEST_CASE("dist: mpirun -n 2 interp eval and sim write what one process writes") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev)");
    test::TempDir tmp;
    const std::string set = (tmp / "set.json").string();
    test::write_neuron_set(set, kModel, {{1, 10}, {2, 300}, {3, 77}});
    const std::string eval = "eval --policy " + quote(kModel) + " --set " + quote(set) +
                             " --concept height --controller pid --suite goal --task 1 --seeds 0-2 -q --out ";
    auto r = run_interp(eval + quote((tmp / "one.json").string()) + " --threads 2");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string table = r.out;
    r = run_interp_mpi(2, eval + quote((tmp / "two.json").string()) + " --threads 1");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(same_bytes(tmp / "one.json", tmp / "two.json"));
    // rank 0 alone prints, and the table is the one-process table but for its time column
    CHECK(r.out.substr(0, r.out.find("CTRL-STEER(PID)") + 40) == table.substr(0, table.find("CTRL-STEER(PID)") + 40));

    const std::string sim = "sim --suite goal --policy " + quote(kModel) + " --task 2 --seeds 0-2 --json --record ";
    r = run_interp(sim + quote((tmp / "one.jsonl").string()) + " --threads 2");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string json = r.out;
    r = run_interp_mpi(2, sim + quote((tmp / "two.jsonl").string()) + " --threads 1");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out == json);
    CHECK(same_bytes(tmp / "one.jsonl", tmp / "two.jsonl"));
}

namespace {

// A one-task, two-episode static evaluation of the embedded policy, to a file given after it.
std::string short_eval(const test::TempDir& tmp) {
    const std::string set = (tmp / "set.json").string();
    test::write_neuron_set(set, kModel, {{1, 10}});
    return " eval --policy " + quote(kModel) + " --set " + quote(set) +
           " --concept height --controller static:2 --no-baseline --suite goal --task 1 --seeds 0-1 -q --out ";
}

int cores_recorded(const std::filesystem::path& file) {
    return nlohmann::json::parse(test::read_file(file.string()))["provenance"]["host"]["cores"].get<int>();
}

}  // namespace

TEST_CASE("dist: a process bound to one core (taskset) uses one, whatever the machine has") {
    test::TempDir tmp;
    const auto r = test::run("taskset -c 0 " + quote(INTERP_BINARY) + short_eval(tmp) + quote((tmp / "bound.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(cores_recorded(tmp / "bound.json") == 1);
}

TEST_CASE("dist: unbound ranks on one host share its cores: each counts its share of every core it may run on") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev)");
    test::TempDir tmp;
    // One rank alone has every core; two share them (on 2 cores: 1 each, where one alone has 2).
    for (const int ranks : {1, 2}) {
        CAPTURE(ranks);
        const auto out = tmp / ("ranks-" + std::to_string(ranks) + ".json");
        const auto r = test::run(test::mpirun_command(ranks) + " --bind-to none " + quote(INTERP_BINARY) + short_eval(tmp) + quote(out.string()));
        REQUIRE_MESSAGE(r.status == 0, r.err);
        CHECK(cores_recorded(out) == std::max(1, interp::available_cores() / ranks));
    }
}

TEST_CASE("dist: a lone episode's forward passes get every core, episodes side by side one each") {
    const int cores = interp::available_cores();
    CHECK(interp::threads_each(1) == cores);
    CHECK(interp::threads_each(2) == 1);
    // One process: the farm's units at once are min(--threads, n).
    CHECK(interp::dist::cores_per_unit(1, 8) == cores);   // one episode, however many threads
    CHECK(interp::dist::cores_per_unit(10, 1) == cores);  // one at a time
    CHECK(interp::dist::cores_per_unit(10, 2) == 1);      // two side by side
    CHECK(interp::dist::cores_per_unit(0, 2) == cores);   // nothing to run
}

TEST_CASE("dist: mpirun -n 2 interp train-rl --task each trains a controller per task on different ranks, as one process does") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev)");
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string();
    test::write_neuron_set(set, policy, {{0, 1}, {1, 2}});
    const std::string train = "train-rl --policy " + quote(policy) + " --set " + quote(set) +
                              " --concept height --suite goal --task each --iterations 1 --episodes 2 --warm-episodes 2 -q --out ";
    std::filesystem::create_directories(tmp / "one");
    std::filesystem::create_directories(tmp / "two");
    auto r = run_interp(train + quote((tmp / "one" / "rl.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp_mpi(2, train + quote((tmp / "two" / "rl.json").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(tmp / "one")) {
        CAPTURE(e.path());
        CHECK(same_bytes(e.path(), tmp / "two" / e.path().filename()));
        ++files;
    }
    CHECK(files == 20);  // a controller and its curve for each of the goal suite's 10 tasks
}

TEST_CASE("dist: under mpirun -n 2 an error is one line with exit 1, a usage error exit 2, and one-process commands refuse") {
    if (!test::mpi_available()) return test::skip("this build has no MPI (libopenmpi-dev)");
    test::TempDir tmp;
    auto r = run_interp_mpi(2, "project " + quote((tmp / "missing").string()) + " -q --out " + quote((tmp / "c.safetensors").string()));
    CHECK(r.status == 1);
    CHECK_MESSAGE(test::interp_lines(r.err) == 1, r.err);
    CHECK(r.err.find((tmp / "missing").string()) != std::string::npos);
    CHECK(!std::filesystem::exists(tmp / "c.safetensors"));

    r = run_interp_mpi(2, "eval --policy " + quote(kModel) + " --set " + quote((tmp / "none.json").string()) +
                              " --concept height --suite goal -q --out " + quote((tmp / "e.json").string()));
    CHECK(r.status == 1);
    CHECK_MESSAGE(test::interp_lines(r.err) == 1, r.err);
    CHECK(!std::filesystem::exists(tmp / "e.json"));

    r = run_interp_mpi(2, "sim --suite goal --seeds 9-1");
    CHECK(r.status == 2);
    CHECK_MESSAGE(count_of(r.err, "--seeds") == 1, r.err);

    r = run_interp_mpi(2, "match --help");
    CHECK(r.status == 1);
    CHECK_MESSAGE(test::interp_lines(r.err) == 1, r.err);
    CHECK(r.err.find("runs as one process") != std::string::npos);
}
