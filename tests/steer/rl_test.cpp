// The RL steering controller in the suites, on the tiny policy fixture: the action's mapping to
// alpha, a training that is the same on 1 and 2 threads, the PID warm start fitting the PID's
// alpha, and controller files that name what they were trained for.
#include <doctest/doctest.h>

#include "helpers.h"
#include "src/steer/rl.h"
#include "src/vla/policy.h"
#include "vla/policy-fixture.h"

using namespace interp;
using namespace interp::model;

namespace {

steer::RlTrainParams small_params(int threads) {
    steer::RlTrainParams p;
    p.iterations = 2;
    p.episodes_per_iteration = 3;
    p.imitation_episodes = 3;
    p.imitation_epochs = 40;
    p.threads = threads;
    p.seed = 7;
    return p;
}

const std::vector<NeuronId> kNeurons = {{0, 3}, {1, 5}};

}  // namespace

TEST_CASE("steer/rl: u in [-1, 1] spans alpha in [0, 20], clipped outside") {
    CHECK(steer::alpha_from_action(-1.0) == 0.0);
    CHECK(steer::alpha_from_action(0.0) == 10.0);
    CHECK(steer::alpha_from_action(1.0) == 20.0);
    CHECK(steer::alpha_from_action(3.0) == 20.0);
    CHECK(steer::alpha_from_action(-2.0) == 0.0);
    CHECK(steer::action_from_alpha(steer::alpha_from_action(0.37)) == doctest::Approx(0.37));
}

TEST_CASE("steer/rl: training is the same on 1 and 2 threads, and the warm start fits the PID's alpha") {
    const vla::VlaModel model(test::tiny_policy());
    const sim::Suite suite = sim::Suite::named("goal");
    steer::RlTraining runs[2];
    for (int threads : {1, 2})
        runs[threads - 1] = steer::train_rl(model, suite, {0, 4}, steer::SteerConcept::height, kNeurons, small_params(threads));
    CHECK(runs[0].trainer->policy().parameters() == runs[1].trainer->policy().parameters());
    REQUIRE(runs[0].curve.size() == 3);  // the warm start, then two iterations
    for (size_t i = 0; i < 3; ++i) {
        CHECK(runs[0].curve[i].return_mean == runs[1].curve[i].return_mean);
        CHECK(runs[0].curve[i].steps == runs[1].curve[i].steps);
    }
    CHECK(runs[0].curve[0].iteration == 0);
    CHECK(runs[0].curve[0].steps > 0);
    // u = alpha / 10 - 1; the PID's alpha moves slowly, so 40 epochs fit it closely
    CHECK(runs[0].curve[0].imitation_mse < 0.02);
    CHECK(runs[0].curve[2].stats.minibatches > 0);

    steer::RlTrainParams scratch = small_params(2);
    scratch.pid_init = false;
    const steer::RlTraining cold = steer::train_rl(model, suite, {0}, steer::SteerConcept::speed, kNeurons, scratch);
    CHECK(cold.curve.size() == 2);  // no warm start
    CHECK(cold.curve[0].iteration == 1);
}

TEST_CASE("steer/rl: a controller file names its concept, set, policy and task, and is refused for others") {
    test::TempDir tmp;
    const vla::VlaModel model(test::tiny_policy());
    const sim::Suite suite = sim::Suite::named("goal");
    steer::RlMeta meta;
    meta.quantity = steer::SteerConcept::speed;
    meta.neurons = kNeurons;
    meta.policy_fingerprint = model.checkpoint().fingerprint();
    meta.suite = "goal";
    meta.task = suite.tasks[2].name;
    steer::RlTrainParams p = small_params(2);
    p.iterations = 1;
    const std::string path = (tmp / "rl.json").string();
    steer::train_rl_file(model, suite, {2}, meta, p, path);
    CHECK(std::filesystem::exists(tmp / "rl.curve.json"));
    const steer::RlPolicy rl = steer::rl_load(path);
    CHECK(rl.meta.task == suite.tasks[2].name);
    CHECK(rl.meta.iterations == 1);
    CHECK(rl.meta.seed == 7);
    const std::string fp = model.checkpoint().fingerprint();
    CHECK_NOTHROW(steer::rl_check_fit(rl, steer::SteerConcept::speed, meta.neurons, fp));
    CHECK(test::error_of([&] { steer::rl_check_fit(rl, steer::SteerConcept::height, meta.neurons, fp); }).find("not height") !=
          std::string::npos);
    CHECK(test::error_of([&] { steer::rl_check_fit(rl, steer::SteerConcept::speed, {{0, 3}}, fp); }).find("another neuron set") !=
          std::string::npos);
    CHECK(test::error_of([&] { steer::rl_check_fit(rl, steer::SteerConcept::speed, meta.neurons, "xxh3:0"); }).find("another policy") !=
          std::string::npos);
}
