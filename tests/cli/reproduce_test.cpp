// interp reproduce through the binary, and the provenance every output file carries: an eval
// file's episodes run again come out identical; a metric or trace edited by hand, a summary that
// no longer follows from the episodes, and another policy are each reported as different, naming
// the field and step, with exit status 1; a file that does not record how it was run is one error
// line.
#include <doctest/doctest.h>

#include <filesystem>
#include <functional>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "src/core/provenance.h"
#include "src/core/threads.h"
#include "interp/motion-fixture.h"
#include "vla/policy-fixture.h"

using test::quote;
using test::run_interp;
using Json = nlohmann::ordered_json;

namespace {

// A tiny policy, a set of its neurons and a PID evaluation of one task on two seeds, with the
// unsteered baseline: four episodes.
struct Evaluated {
    test::TempDir tmp;
    std::string policy = (tmp / "policy").string(), set = (tmp / "set.json").string(), eval = (tmp / "eval.json").string();
    Evaluated() {
        test::tiny_policy_write(policy);
        test::write_neuron_set(set, policy, {{0, 3}, {1, 10}, {1, 40}});
        const auto r = run_interp("eval --policy " + quote(policy) + " --set " + quote(set) +
                                  " --concept height --controller pid --suite goal --task 1 --seeds 0-1 -q --out " + quote(eval));
        REQUIRE_MESSAGE(r.status == 0, r.err);
    }
    // A copy of the file with `edit` applied.
    std::string edited(const std::string& name, const std::function<void(Json&)>& edit) const {
        Json j = Json::parse(test::read_file(eval));
        edit(j);
        const std::string path = (tmp / name).string();
        test::write_file(path, j.dump());
        return path;
    }
};

}  // namespace

TEST_CASE("cli.reproduce: an eval file's episodes run again identical, on any thread count and for a sample") {
    Evaluated e;
    auto r = run_interp("reproduce -q " + quote(e.eval));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("4 of 4 episodes identical") != std::string::npos);
    CHECK(r.out.find("the file's summaries follow from its episodes") != std::string::npos);
    CHECK(r.out.find("provenance: the same build, libraries, kernels, CPU, threads, cores and ranks") != std::string::npos);
    // Another thread count than the file's (every core, eval's default): the same episodes.
    r = run_interp("reproduce -q --threads " + std::to_string(interp::available_cores() + 1) + " --episodes 2 " + quote(e.eval));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("2 of 2 episodes identical (of the file's 4)") != std::string::npos);
    CHECK(r.out.find("host.threads") != std::string::npos);  // named among the provenance that differs
}

TEST_CASE("cli.reproduce: a metric or a trace edited by hand, a summary edited, and another policy are reported where they differ") {
    Evaluated e;
    const std::string metric = e.edited("metric.json", [](Json& j) { j["episodes"][3]["metrics"]["height_mean"] = 1.5; });
    auto r = run_interp("reproduce -q " + quote(metric));
    CHECK(r.status == 1);
    CHECK(r.err.empty());
    CHECK(r.out.find("differs at metrics.height_mean: 1.5 recorded") != std::string::npos);
    CHECK(r.out.find("3 of 4 episodes identical") != std::string::npos);

    const std::string trace = e.edited("trace.json", [](Json& j) { j["episodes"][1]["trace"]["height_m"][5] = 0.75; });
    r = run_interp("reproduce -q " + quote(trace));
    CHECK(r.status == 1);
    CHECK(r.out.find("differs at trace.height_m[5]: 0.75 recorded") != std::string::npos);
    // The summaries are recomputed from the traces, so they no longer follow.
    CHECK(r.out.find("the file's summaries do not follow from its episodes: summary[0]") != std::string::npos);

    const std::string summary = e.edited("summary.json", [](Json& j) { j["summary"][1]["aat"] = 123.0; });
    r = run_interp("reproduce -q --episodes 1 " + quote(summary));
    CHECK(r.status == 1);
    CHECK(r.out.find("1 of 1 episodes identical") != std::string::npos);
    CHECK(r.out.find("summary[1].aat: 123") != std::string::npos);

    test::TinyPolicyOptions other;
    other.seed = 1001;
    const std::string policy_b = (e.tmp / "other-policy").string();
    test::tiny_policy_write(policy_b, other);
    r = run_interp("reproduce -q --policy " + quote(policy_b) + " " + quote(e.eval));
    CHECK(r.status == 1);
    CHECK(r.out.find("changed since: policy: the file was made with xxh3:") != std::string::npos);
    CHECK(r.out.find("differs at") != std::string::npos);
}

TEST_CASE("cli.reproduce: a file that does not record how it was run, or is no result, is one error line (an option for another kind of file: usage)") {
    Evaluated e;
    const std::string old = e.edited("old.json", [](Json& j) { j.erase("methods"); j.erase("provenance"); });
    auto r = run_interp("reproduce -q " + quote(old));
    CHECK(r.status == 1);
    CHECK(r.out.empty());
    CHECK(r.err == "interp: " + old + ": records no controllers ('methods'): it was written before interp recorded them; run interp eval again\n");
    const std::string policy_json = (e.tmp / "policy" / "config.json").string();
    r = run_interp("reproduce " + quote(policy_json));
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("interp reproduce runs again") != std::string::npos);
    r = run_interp("reproduce " + quote((e.tmp / "missing.json").string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("no such file") != std::string::npos);
    r = run_interp("reproduce " + quote(e.set) + " --policy " + quote(e.policy));  // an eval file's option for a set
    CHECK(r.status == 2);
    CHECK(r.err.find("--policy: applies to evaluation files") != std::string::npos);
}

TEST_CASE("provenance: an eval file, a policy's config and --version say which build, command, threads and libraries made them") {
    Evaluated e;
    const Json j = Json::parse(test::read_file(e.eval));
    REQUIRE(j.contains("provenance"));
    const Json& p = j["provenance"];
    CHECK(p["interp"]["version"] == "0.1.0");
    CHECK(p["interp"]["commit"].get<std::string>().size() >= 7);
    CHECK(p["command"][1] == "eval");
    CHECK(p["host"]["threads"] == interp::available_cores());  // eval's default: every core
    CHECK(p["host"]["cores"] == interp::available_cores());  // the cores this process may run on, whatever --threads asks
    CHECK(p["host"]["ranks"] == 1);
    CHECK(p["libraries"]["mujoco"] == "2.2.2");
    CHECK(p["libraries"]["openblas"].get<std::string>().find("OpenBLAS") == 0);
    CHECK(p["date"].get<std::string>().size() == 20);
    // The CPU by name and by family and model: a virtual machine's "AMD EPYC" alone does not say
    // which microarchitecture the figures came from.
    const std::string cpu = p["host"]["cpu"].get<std::string>();
    CHECK(cpu == interp::cpu_name());
    if (test::read_file("/proc/cpuinfo").find("cpu family") != std::string::npos) CHECK(cpu.find(" (family ") != std::string::npos);
    CHECK(j["methods"][1]["controllers"][0]["kind"] == "pid");
    CHECK(j["methods"][1]["controllers"][0]["kp"] == 4.0);
    const auto r = run_interp("--version");
    CHECK(r.out.find("interp 0.1.0 (") == 0);
}

TEST_CASE("cli.reproduce: a projection cache's layers, candidates and a set are made again identical, and an edit or another model is told") {
    test::MotionFixture f;
    const std::string cand = (f.dir / "cand.json").string(), set = (f.dir / "set.json").string();
    auto r = run_interp("match -q --cache " + quote(f.cache.string()) + " --model " + quote(f.model.string()) +
                        " --concept motion --out " + quote(cand));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    r = run_interp("filter -q " + quote(cand) + " --auto --keep 4 --out " + quote(set));
    REQUIRE_MESSAGE(r.status == 0, r.err);

    r = run_interp("reproduce " + quote(f.cache.string()) + " --layers 3-4");
    CHECK_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("layer 3  identical") != std::string::npos);
    CHECK(r.out.find("layer 4  identical") != std::string::npos);
    r = run_interp("reproduce " + quote(cand));
    CHECK_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("candidates  identical") != std::string::npos);
    r = run_interp("reproduce " + quote(set));
    CHECK_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("set   identical") != std::string::npos);

    // A cosine edited in the candidates, a purity in the set.
    Json j = Json::parse(test::read_file(cand));
    j["neurons"][2]["cosine"] = 0.125;
    test::write_file(cand, j.dump());
    r = run_interp("reproduce " + quote(cand));
    CHECK(r.status == 1);
    CHECK(r.out.find("differs at neurons[2].cosine: 0.125 recorded") != std::string::npos);
    j = Json::parse(test::read_file(set));
    j["neurons"][0]["purity"] = 0.5;
    test::write_file(set, j.dump());
    r = run_interp("reproduce " + quote(set));
    CHECK(r.status == 1);
    CHECK(r.out.find("differs at neurons[0].purity: 0.5 recorded") != std::string::npos);

    // The cache against another model of the same shape: said, and the layer differs.
    interp::model::SynthParams other = test::fixture_params();
    other.seed += 1;
    test::synth(f.dir / "other", other);
    r = run_interp("reproduce " + quote(f.cache.string()) + " --model " + quote((f.dir / "other").string()));
    CHECK(r.status == 1);
    CHECK(r.out.find("changed since: model: the cache was made from xxh3:") != std::string::npos);
    CHECK(r.out.find("layer 0  differs at neuron 0: ") != std::string::npos);
    // The cache's provenance names the kernel it ran.
    CHECK(r.out.find("projection kernel") != std::string::npos);
}

TEST_CASE("provenance: the report shows how each file was made and warns when files side by side were made by different builds") {
    Evaluated e;
    const std::string first = e.edited("first-build.json", [](Json& j) { j["provenance"]["kernels"]["projection"] = "bf16"; });
    const std::string other = e.edited("other-build.json", [](Json& j) {
        j["provenance"]["interp"]["commit"] = "0123456789abcdef0123456789abcdef01234567";
        j["provenance"]["kernels"]["projection"] = "f32";
        j["provenance"]["renderer"] = "OSMesa";  // what the first file's step did not use: no difference
    });
    const std::string report = (e.tmp / "report").string();
    auto r = run_interp("report --model " + quote(e.policy) + " --set " + quote(e.set) + " --eval " + quote(first) + " --eval " +
                        quote(other) + " --out " + quote(report));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string html = test::read_file(e.tmp / "report" / "index.html");
    CHECK(html.find("How these files were made") != std::string::npos);
    CHECK(html.find(other + " were made differently: interp.commit") != std::string::npos);
    CHECK(html.find("kernels.projection bf16 against f32") != std::string::npos);
    CHECK(html.find("renderer") == std::string::npos);
    CHECK(html.find(" eval --policy " + e.policy) != std::string::npos);  // each file's command
    // A policy folder's config says how it was trained.
    CHECK(Json::parse(test::read_file(e.tmp / "policy" / "config.json"))["provenance"]["interp"]["version"] == "0.1.0");
}

TEST_CASE("cli.reproduce: a folder where a file belongs is said to be one, by reproduce and by a controller's reader") {
    Evaluated e;
    auto r = run_interp("reproduce " + quote(e.tmp.path().string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + e.tmp.path().string() + ": a folder; give one result file (a paper table's are its height-SUITE.json and speed-SUITE.json)\n");
    r = run_interp("eval --policy " + quote(e.policy) + " --set " + quote(e.set) + " --concept height --controller rl:" +
                   quote(e.tmp.path().string()) + " --suite goal --task 1 --seeds 0");
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + e.tmp.path().string() + ": a folder, not a file\n");
    r = run_interp("reproduce --episodes -1 " + quote(e.eval));
    CHECK(r.status == 2);
}
