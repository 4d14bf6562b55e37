// The committed embedded model, models/minivla, through the binary: every discovery command runs
// on it unchanged; read through model.norm (project --final-norm, as the model reads its last
// layer), `interp match --concept motion` finds neurons whose top token is the motion word they
// matched; and steering the neurons it finds for "up" raises the tool (mean and 95th-percentile
// height over the same seeds), while the neurons of an unrelated word do not. The numbers are
// deterministic for the committed weights; bench/RESULTS.md has the larger run.
#include <doctest/doctest.h>

#include <set>

#include <nlohmann/json.hpp>

#include "helpers.h"

using test::quote;
using test::run_interp;

namespace {

const std::string kModel = INTERP_TESTS_DIR "/../models/minivla";

struct Heights {
    double mean = 0, p95 = 0, success = 0;
};

// The goal suite's tasks over five evaluation seeds, unsteered or with `set` replaced by alpha.
Heights rollout(const std::string& set, double alpha) {
    std::string args = "sim --suite goal --policy " + quote(kModel) + " --seeds 0-4 --threads 2 --json";
    if (!set.empty()) args += " --set " + quote(set) + " --mode replace --alpha " + std::to_string(alpha);
    const test::RunResult r = run_interp(args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json j = nlohmann::json::parse(r.out);
    return {j["height_mean"].get<double>(), j["height_p95"].get<double>(), j["success_rate"].get<double>()};
}

// The k=5 candidates `interp match` finds for one word, all kept, as a neuron set.
std::string word_set(const test::TempDir& tmp, const std::string& cache, const std::string& word) {
    const std::string candidates = (tmp / (word + "-candidates.json")).string(), set = (tmp / (word + "-set.json")).string();
    auto r = run_interp("match --cache " + quote(cache) + " --model " + quote(kModel) + " --tokens " + word + " -q --out " +
                        quote(candidates));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    nlohmann::json decisions = nlohmann::json::array();
    const nlohmann::json found = nlohmann::json::parse(test::read_file(candidates));
    for (const auto& n : found["neurons"])
        decisions.push_back({{"layer", n["layer"]}, {"index", n["index"]}, {"decision", "keep"}, {"reason", "k-NN of " + word}});
    test::write_file(tmp / (word + "-decisions.json"), decisions.dump());
    r = run_interp("filter " + quote(candidates) + " --decisions " + quote((tmp / (word + "-decisions.json")).string()) +
                   " -q --out " + quote(set));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return set;
}

// Projects the model into tmp/NAME.safetensors; returns project's stderr.
std::string project(const test::TempDir& tmp, const std::string& name, const std::string& options) {
    const auto r = run_interp("project " + quote(kModel) + " --out " + quote((tmp / (name + ".safetensors")).string()) +
                              " --threads 2 " + options);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return r.err;
}

}  // namespace

TEST_CASE("minivla: inspect reads it, and project says the raw reading is flat and the final-norm one is not") {
    test::TempDir tmp;
    const auto r = run_interp("inspect " + quote(kModel));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("other tensors") != std::string::npos);
    const std::string raw = project(tmp, "raw", ""), normed = project(tmp, "normed", "--final-norm");
    CHECK(raw.find("nearly uniform") != std::string::npos);
    CHECK(raw.find("--final-norm") != std::string::npos);
    CHECK(normed.find("top-1 probability median") != std::string::npos);
    CHECK(normed.find("nearly uniform") == std::string::npos);
}

TEST_CASE("minivla: match --concept motion finds, for at least 5 of the 6 words, a neuron whose top token is the word") {
    test::TempDir tmp;
    project(tmp, "projection", "--final-norm");
    const std::string candidates = (tmp / "candidates.json").string();
    const auto r = run_interp("match --cache " + quote((tmp / "projection.safetensors").string()) + " --model " + quote(kModel) +
                              " --concept motion -q --out " + quote(candidates));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json matched = nlohmann::json::parse(test::read_file(candidates));
    std::set<std::string> found;
    for (const auto& n : matched["neurons"]) {
        const std::string word = n["matched_token"], top = n["top_tokens"][0]["piece"];
        if (top == "\xe2\x96\x81" + word) found.insert(word);  // U+2581, SentencePiece's word start
    }
    std::string words;
    for (const auto& w : found) words += w + " ";
    MESSAGE("motion words with a candidate whose top token is the word: ", words);
    CHECK(found.size() >= 5);
}

TEST_CASE("minivla: a split word's own fragments are not its concept: the 'p' neurons 'rapid' matches get purity 0") {
    // concepts/speed.json's "rapid" splits into ▁ r a p id; its nearest neurons write "p", the
    // mean of those pieces lying near each fragment. --auto must not keep them.
    test::TempDir tmp;
    project(tmp, "projection", "--final-norm");
    const std::string candidates = (tmp / "candidates.json").string();
    const auto r = run_interp("match --cache " + quote((tmp / "projection.safetensors").string()) + " --model " + quote(kModel) +
                              " --concept speed -q --out " + quote(candidates));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const nlohmann::json matched = nlohmann::json::parse(test::read_file(candidates));
    int fragments = 0, whole = 0;
    for (const auto& n : matched["neurons"]) {
        const std::string top = n["top_tokens"][0]["piece"];
        if (n["matched_token"] == "rapid" && top == "p") {
            ++fragments;
            CHECK(n["purity"].get<double>() < 0.05);
            CHECK(n["suggested"] == "reject");
        }
        if (n["matched_token"] == "slow" && top == "\xe2\x96\x81slow") whole += n["purity"].get<double>() >= 0.25;
    }
    CHECK(fragments >= 3);
    CHECK(whole >= 3);  // a word that is one piece still counts it
}

TEST_CASE("minivla: replacing the up neurons raises the tool while an unrelated word's do not") {
    test::TempDir tmp;
    project(tmp, "projection", "--final-norm");
    const std::string cache = (tmp / "projection.safetensors").string();
    const Heights plain = rollout("", 0);
    const Heights up = rollout(word_set(tmp, cache, "up"), 20);
    const Heights plate = rollout(word_set(tmp, cache, "plate"), 20);
    MESSAGE("unsteered: height mean ", plain.mean, " p95 ", plain.p95, " success ", plain.success);
    MESSAGE("up x20:    height mean ", up.mean, " p95 ", up.p95, " success ", up.success);
    MESSAGE("plate x20: height mean ", plate.mean, " p95 ", plate.p95, " success ", plate.success);
    CHECK(plain.success >= 0.5);
    // Measured (model card): unsteered 0.104 / 0.164 m, up 0.191 / 0.201 m, plate 0.096 / 0.160 m.
    CHECK(up.mean > plain.mean + 0.02);
    CHECK(up.p95 > plain.p95 + 0.005);
    CHECK(plate.p95 < plain.p95 + 0.002);
    CHECK(plate.mean - plain.mean < 0.5 * (up.mean - plain.mean));
}
