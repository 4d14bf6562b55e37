// The acting policy: its action is what the training network's logits say on the same sequence
// (BOS, the projected observation, the instruction, the separator, the chosen words: the engine
// and the training network agree, so this checks the assembly order and the feedback of the
// previous action); the FFN hook changes the action; a folder or suite that does not fit is one
// error line naming the file.
#include "src/vla/policy.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <doctest/doctest.h>

#include "helpers.h"
#include "vla/policy-fixture.h"

using namespace interp;
using namespace interp::model;

namespace {

// softmax(logits[ids]), in double, as the hand computation's own code.
std::vector<double> hand_softmax(const float* logits, const std::vector<int64_t>& ids) {
    std::vector<double> p;
    double top = -1e300, sum = 0;
    for (int64_t id : ids) top = std::max(top, double(logits[id]));
    for (int64_t id : ids) p.push_back(std::exp(double(logits[id]) - top));
    for (double v : p) sum += v;
    for (double& v : p) v /= sum;
    return p;
}

}  // namespace

TEST_CASE("vla policy: each step's action is the training network's logits on the same sequence, read as the grammar says") {
    test::TempDir dir;
    policy::Network<float> network = test::tiny_policy_write(dir / "policy");
    const vla::VlaModel model((dir / "policy").string());
    const sim::Suite suite = sim::Suite::named("goal");
    model.check_suite(suite);
    const sim::Task& task = suite.tasks.at(2);  // put the red cube on the plate
    sim::Env env(*suite.scene);
    sim::task_reset(task, suite, env, 3);
    vla::VlaPolicy acting(model, task.instruction);

    const std::vector<int64_t> instruction = vla::instruction_tokens(model.checkpoint().tokenizer(), task.instruction);
    const vla::PhraseTokens& phrase = model.phrase();
    const int64_t slots = model.layout().slots, S = static_cast<int64_t>(phrase.slot_words.size());
    const int64_t separator_at = 1 + slots + static_cast<int64_t>(instruction.size());
    const int64_t V = network.config().vocab;
    sim::Action previous;  // before the first step: no motion, the gripper open
    int decided = 0;       // slots whose most probable word has p > 0.6: the logits are not all near a tie
    for (int step = 0; step < 4; ++step) {
        const sim::Observation observation = env.observe();
        const sim::Action action = acting.act(observation);
        REQUIRE(acting.words().size() == static_cast<size_t>(S));

        policy::Batch batch;
        batch.size = 1;
        batch.tokens = {model.checkpoint().tokenizer().bos_id()};
        batch.tokens.insert(batch.tokens.end(), slots, -1);
        batch.tokens.insert(batch.tokens.end(), instruction.begin(), instruction.end());
        batch.tokens.push_back(phrase.separator);
        batch.tokens.insert(batch.tokens.end(), acting.words().begin(), acting.words().end() - 1);
        batch.length = static_cast<int64_t>(batch.tokens.size());
        CHECK(batch.length == vla::step_length(slots, static_cast<int64_t>(instruction.size()), S));
        batch.targets.assign(batch.tokens.size(), -1);
        batch.observations.resize(slots * model.layout().dim());
        vla::encode_observation(model.layout(), observation, previous, batch.observations.data());
        network.forward(batch);

        std::vector<std::vector<double>> hand;
        for (int64_t s = 0; s < S; ++s) {
            hand.push_back(hand_softmax(network.logits().data() + (separator_at + s) * V, phrase.slot_words[s]));
            const auto best = std::max_element(hand[s].begin(), hand[s].end()) - hand[s].begin();
            CHECK(acting.words()[s] == phrase.slot_words[s][best]);
            decided += hand[s][best] > 0.6;
            for (size_t w = 0; w < hand[s].size(); ++w) CHECK(acting.probabilities()[s][w] == doctest::Approx(hand[s][w]).epsilon(1e-5));
        }
        // f32 logits from two implementations agree to about 1e-6; the probabilities to 1e-5.
        const sim::Action expected = vla::action_from_probabilities(model.grammar(), hand);
        CHECK(action.dx == doctest::Approx(expected.dx).epsilon(1e-4));
        CHECK(action.dy == doctest::Approx(expected.dy).epsilon(1e-4));
        CHECK(action.dz == doctest::Approx(expected.dz).epsilon(1e-4));
        CHECK(action.gripper == doctest::Approx(expected.gripper).epsilon(1e-4));
        CHECK(acting.previous().dz == action.dz);
        previous = action;
        env.step(action);
    }
    CHECK(decided > 0);
}

TEST_CASE("vla policy: the FFN hook acts on every forward of a step and changes the action, and without it the action comes back") {
    const vla::VlaModel model(test::tiny_policy());
    const sim::Suite suite = sim::Suite::named("goal");
    sim::Env env(*suite.scene);
    sim::task_reset(suite.tasks.at(0), suite, env, 0);
    const sim::Observation observation = env.observe();
    auto act = [&](const FfnHook& hook) {
        vla::VlaPolicy policy(model, suite.tasks.at(0).instruction);
        policy.hook() = hook;
        const sim::Action a = policy.act(observation);
        return std::vector<double>{a.dx, a.dy, a.dz, a.gripper};
    };
    FfnHook steer;
    steer.mode = HookMode::replace;
    for (int64_t i = 0; i < 64; ++i) {
        steer.neurons.push_back({1, i});
        steer.alpha.push_back(4.0f);
    }
    const std::vector<double> plain = act({}), steered = act(steer);
    CHECK(plain != steered);
    CHECK(act({}) == plain);  // the same step again without the hook: deterministic
    steer.mode = HookMode::none;
    CHECK(act(steer) == plain);
}

TEST_CASE("vla policy: an episode acts the same on any thread (episodes run side by side in interp sim)") {
    const vla::VlaModel model(test::tiny_policy());
    const sim::Suite suite = sim::Suite::named("goal");
    auto episode = [&] {
        sim::Env env(*suite.scene);
        sim::task_reset(suite.tasks.at(3), suite, env, 1);
        vla::VlaPolicy policy(model, suite.tasks.at(3).instruction);
        std::vector<double> trace;
        for (int step = 0; step < 30; ++step) {
            const sim::Action a = policy.act(env.observe());
            trace.insert(trace.end(), {a.dx, a.dy, a.dz, a.gripper});
            env.step(a);
        }
        return trace;
    };
    // The engine's buffers sit wherever each thread's heap puts them; before its activations
    // were aligned, Eigen's scalar head made a spawned thread's logits differ in the last bits.
    const std::vector<double> here = episode();
    std::vector<double> there, beside;
    std::thread alone([&] { there = episode(); });
    alone.join();
    std::thread concurrent([&] { beside = episode(); });
    const std::vector<double> again = episode();
    concurrent.join();
    CHECK(there == here);
    CHECK(beside == here);
    CHECK(again == here);
}

TEST_CASE("vla policy: a folder from the trainer opens and acts: every slot a distribution, every command within the grammar's range") {
    test::TempDir dir;
    vla::train_policy(test::tiny_train_params(1), (dir / "trained").string(), false);

    const vla::VlaModel model((dir / "trained").string());
    const sim::Suite suite = sim::Suite::named("goal");
    model.check_suite(suite);
    double v_fast = 0;
    for (const vla::Slot& slot : model.grammar().slots)
        if (slot.name == "speed") v_fast = *std::max_element(slot.values.begin(), slot.values.end());
    sim::Env env(*suite.scene);
    sim::task_reset(suite.tasks.at(4), suite, env, 0);
    vla::VlaPolicy policy(model, suite.tasks.at(4).instruction);
    for (int step = 0; step < 10; ++step) {
        const sim::Action a = policy.act(env.observe());
        for (const std::vector<double>& slot : policy.probabilities()) {
            double sum = 0;
            for (double q : slot) sum += q;
            CHECK(sum == doctest::Approx(1.0).epsilon(1e-12));
        }
        for (double delta : {a.dx, a.dy, a.dz}) CHECK(std::fabs(delta) <= v_fast + 1e-12);
        CHECK(std::fabs(a.gripper) <= 1.0);
        env.step(a);
    }
}

TEST_CASE("vla policy: a folder without the projector, the grammar or the observation layout, or with a grammar word that is not one piece, is one error naming the file") {
    test::TempDir dir;
    auto error = [&](const std::string& name, const test::TinyPolicyOptions& options) {
        test::tiny_policy_write(dir / name, options);
        return test::error_of([&] { vla::VlaModel model((dir / name).string()); });
    };
    const std::string root = dir.path().string();
    test::TinyPolicyOptions no_projector;
    no_projector.projector_tensors = false;
    CHECK(error("a", no_projector) == root + "/a/model.safetensors: no tensor 'projector.fc1.weight': a policy folder holds its "
                                             "observation projector (projector.fc1/fc2) beside the LLaMA tensors");
    test::TinyPolicyOptions no_grammar;
    no_grammar.grammar = false;
    CHECK(error("b", no_grammar) == root + "/b/config.json: interp_policy has no \"grammar\" (a policy folder written by interp "
                                           "train-policy has one)");
    test::TinyPolicyOptions no_observation;
    no_observation.observation = false;
    CHECK(error("c", no_observation) == root + "/c/config.json: interp_policy has no \"observation\" (a policy folder written by "
                                               "interp train-policy has one)");
    test::TinyPolicyOptions split_word;
    split_word.grammar_word = "upward";
    CHECK(error("d", split_word) == root + "/d/tokenizer.model: the tokenizer has no single piece for the grammar word 'upward'");

    // config.json's projector shape against the tensors and the layout.
    test::tiny_policy_write(dir / "e");
    const test::fs::path config = dir / "e" / "config.json";
    const std::string original = test::read_file(config);
    auto with_projector = [&](const char* key, int64_t value) {
        nlohmann::json j = nlohmann::json::parse(original);
        j["interp_policy"]["projector"][key] = value;
        test::write_file(config, j.dump());
        return test::error_of([&] { vla::VlaModel model((dir / "e").string()); });
    };
    const std::string dim = nlohmann::json::parse(original)["interp_policy"]["observation"]["dim"].dump();
    CHECK(with_projector("hidden_size", 25) == root + "/e/model.safetensors: tensor 'projector.fc1.weight': shape [24, " + dim +
                                                   "], but config.json implies [25, " + dim + "]");
    CHECK(with_projector("prefix_vectors", 2).rfind(root + "/e/config.json: interp_policy.projector: prefix_vectors 2, but the "
                                                           "observation layout has ", 0) == 0);

    // A plain LLaMA checkpoint, not a policy.
    test::synth(dir / "plain", test::small_params());
    CHECK(test::error_of([&] { vla::VlaModel model((dir / "plain").string()); }) ==
          root + "/plain/config.json: no \"interp_policy\" object: not a policy folder (interp train-policy writes one)");
}

TEST_CASE("vla policy: a suite whose scene the observation layout does not cover is refused once, naming config.json") {
    test::TempDir dir;
    test::TinyPolicyOptions goal_only;
    goal_only.suites = {"goal"};
    test::tiny_policy_write(dir / "policy", goal_only);
    const vla::VlaModel model((dir / "policy").string());
    CHECK_NOTHROW(model.check_suite(sim::Suite::named("goal")));
    const std::string e = test::error_of([&] { model.check_suite(sim::Suite::named("long")); });
    CHECK(e.rfind((dir / "policy" / "config.json").string() + ": ", 0) == 0);
    CHECK(e.find("the model was trained on other suites") != std::string::npos);
}
