// Training the embedded VLA end to end at a tiny size: the folder it writes, determinism for a
// seed (byte-identical weights on one thread, and on two), and the training seeds' guard.
#include <doctest/doctest.h>

#include "helpers.h"
#include "src/model/checkpoint.h"
#include "src/policy/network-file.h"
#include "src/vla/train.h"
#include "vla/policy-fixture.h"

using namespace interp;
using namespace interp::model;
using namespace interp::vla;
namespace fs = std::filesystem;

namespace {

TrainParams tiny(int threads) { return test::tiny_train_params(threads); }

}  // namespace

TEST_CASE("vla train: a short training writes a policy folder, the same bytes for a seed on 1 and 2 threads") {
    test::TempDir tmp;
    std::vector<TrainProgress> seen;
    const TrainSummary a = train_policy(tiny(1), (tmp / "a").string(), false, [&](const TrainProgress& p) {
        if (p.stage == TrainProgress::Stage::training) seen.push_back(p);
    });
    train_policy(tiny(1), (tmp / "b").string(), false);
    train_policy(tiny(2), (tmp / "c").string(), false);
    for (const char* f : {"model.safetensors", "config.json", "tokenizer.model"}) {
        CAPTURE(f);
        CHECK(test::read_file(tmp / "a" / f) == test::read_file(tmp / "b" / f));
        CHECK(test::read_file(tmp / "a" / f) == test::read_file(tmp / "c" / f));
    }
    CHECK(a.episodes == 10);
    CHECK(a.kept >= 9);
    CHECK(a.samples > 500);
    // It learns: the loss of the last reported steps is well under the first's.
    REQUIRE(seen.size() >= 2);
    CHECK(seen.back().loss < 0.7 * seen.front().loss);

    // The folder is a LLaMA checkpoint with the projector beside it and the policy's description.
    const Checkpoint ck((tmp / "a").string());
    CHECK(ck.forward_refusal().empty());
    const nlohmann::json policy = policy::network_policy_config((tmp / "a").string());
    CHECK(policy["observation"]["slots"] == 6);
    CHECK(policy["grammar"]["slots"].size() == 5);
    CHECK(policy["suites"] == nlohmann::json::array({"goal"}));
    for (const char* word : {"up", "down", "left", "right", "forward", "backward", "fast", "slow", "open", "close", "hold"})
        CHECK_MESSAGE(ck.tokenizer().find_word(word).has_value(), word);
}

TEST_CASE("vla train: evaluation and reserved seeds are never trained on, and bad parameters are refused") {
    test::TempDir tmp;
    TrainParams p = tiny(1);
    p.demos.first_seed = 999;
    CHECK(test::error_of([&] { train_policy(p, (tmp / "x").string(), false); }) ==
          "demonstrations: first seed 999 is below 1000 (seeds 0-49 are for evaluation, 50-999 reserved)");
    CHECK(!fs::exists(tmp / "x"));
    p = tiny(1);
    p.steps = 0;
    CHECK(test::error_of([&] { train_policy(p, (tmp / "x").string(), false); }) ==
          "train-policy: steps must be at least 1, not 0");
    fs::create_directories(tmp / "full");
    test::write_file(tmp / "full" / "keep.txt", "x");
    CHECK(test::error_of([&] { train_policy(tiny(1), (tmp / "full").string(), false); })
              .find("exists and is not empty (use --force to replace it)") != std::string::npos);
    CHECK(test::read_file(tmp / "full" / "keep.txt") == "x");
}

TEST_CASE("vla train: co-training on sentences about motion is recorded and the same bytes on 1 and 2 threads") {
    test::TempDir tmp;
    TrainParams one = tiny(1), two = tiny(2);
    one.text_fraction = two.text_fraction = 0.25;
    train_policy(one, (tmp / "a").string(), false);
    train_policy(two, (tmp / "b").string(), false);
    train_policy(tiny(1), (tmp / "plain").string(), false);
    CHECK(test::read_file(tmp / "a" / "model.safetensors") == test::read_file(tmp / "b" / "model.safetensors"));
    CHECK(test::read_file(tmp / "a" / "model.safetensors") != test::read_file(tmp / "plain" / "model.safetensors"));
    const nlohmann::json training = policy::network_policy_config((tmp / "a").string())["training"];
    CHECK(training["co_training_text"]["fraction"] == 0.25);
    CHECK(training["co_training_text"]["sentences"] == 108);
    CHECK(!policy::network_policy_config((tmp / "plain").string())["training"].contains("co_training_text"));
}
