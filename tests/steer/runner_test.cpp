// The steering runner on the committed policy (models/minivla): unsteered it is `interp sim
// --policy`'s rollout step for step; a controller's alpha reaches the hook after the warm-up; and
// an evaluation's file is byte-identical whatever the thread count.
#include <doctest/doctest.h>

#include <memory>

#include "src/core/error.h"
#include "src/sim/rollout.h"
#include "src/steer/eval-file.h"
#include "src/steer/runner.h"
#include "src/vla/policy.h"

using namespace interp;

namespace {

const std::string kModel = INTERP_TESTS_DIR "/../models/minivla";

const vla::VlaModel& minivla() {
    static const vla::VlaModel m(kModel);
    return m;
}

steer::Channel channel(steer::SteerConcept quantity, steer::ControllerMaker make) {
    steer::Channel c;
    c.quantity = quantity;
    c.neurons = {{0, 17}, {1, 200}, {3, 505}};
    c.make_controller = std::move(make);
    return c;
}

steer::ControllerMaker pid() {
    return [](int, uint64_t) { return std::make_unique<steer::PidController>(); };
}

}  // namespace

TEST_CASE("steer/runner: unsteered, an episode is the policy's own rollout, the warm-up left out of the traces") {
    const sim::Suite suite = sim::Suite::named("goal");
    sim::Env env(*suite.scene);
    const std::vector<steer::Channel> channels = {
        channel(steer::SteerConcept::height, [](int, uint64_t) { return std::make_unique<steer::NoSteering>(); })};
    for (int task : {0, 3}) {
        const sim::SuiteEvaluation plain = sim::evaluate_suite(suite, env, {task}, {1}, [](const sim::Task& t, uint64_t) -> sim::Policy {
            return [policy = std::make_shared<vla::VlaPolicy>(minivla(), t.instruction)](const sim::Observation& o) { return policy->act(o); };
        });
        const sim::EpisodeResult& reference = plain.tasks[0].episodes[0];
        steer::NoSteering none;
        const steer::SteeredEpisode e = steer::run_steered_episode(minivla(), suite, task, 1, env, steer::SteerPlan{channels}, {&none});
        CHECK(e.success == reference.success);
        REQUIRE(e.steps == reference.steps());
        REQUIRE(e.execution_steps() == e.steps - steer::kWarmupSteps);
        for (int t = 0; t < e.execution_steps(); ++t)
            CHECK(e.height_m[t] == doctest::Approx(reference.trace[t + steer::kWarmupSteps].ee_height).epsilon(1e-5));
        for (uint8_t steered : e.channels[0].steered) CHECK_FALSE(steered);
    }
}

TEST_CASE("steer/runner: a static controller's alpha is the hook's at every execution step, and c* = 2 h0 for height") {
    const sim::Suite suite = sim::Suite::named("goal");
    sim::Env env(*suite.scene);
    const std::vector<steer::Channel> channels = {
        channel(steer::SteerConcept::height, [](int, uint64_t) { return std::make_unique<steer::StaticController>(6.0); })};
    steer::StaticController six(6.0);
    const steer::SteeredEpisode e = steer::run_steered_episode(minivla(), suite, 0, 2, env, steer::SteerPlan{channels}, {&six});
    const steer::ChannelTrace& c = e.channels[0];
    REQUIRE(e.execution_steps() > 0);
    CHECK(c.alpha.size() == 3u * e.execution_steps());
    for (float a : c.alpha) CHECK(a == 6.0f);
    for (uint8_t steered : c.steered) CHECK(steered);
    CHECK(c.first_value == doctest::Approx(e.height_m[0]).epsilon(1e-5));
    CHECK(c.target == doctest::Approx(2.0 * c.first_value));
    // the warm-up recorded the set's activations, so step 0's controller saw real values
    CHECK((c.activations[0] != 0.0f || c.activations[1] != 0.0f || c.activations[2] != 0.0f));
    CHECK(steer::concept_target(steer::SteerConcept::speed, 3.0) == steer::kSpeedTargetCmS);
}

TEST_CASE("steer/runner: measuring the hook's effect costs the episode nothing: the same steps, and a row per steered step") {
    const sim::Suite suite = sim::Suite::named("goal");
    sim::Env env(*suite.scene);
    const std::vector<steer::Channel> channels = {
        channel(steer::SteerConcept::height, [](int, uint64_t) { return std::make_unique<steer::StaticController>(6.0); })};
    steer::StaticController six(6.0);
    const steer::SteeredEpisode plain = steer::run_steered_episode(minivla(), suite, 0, 2, env, steer::SteerPlan{channels}, {&six});
    const steer::SteeredEpisode measured = steer::run_steered_episode(minivla(), suite, 0, 2, env, steer::SteerPlan{channels, true}, {&six});
    CHECK(plain.hook_effect_m.empty());
    CHECK(measured.height_m == plain.height_m);
    CHECK(measured.position_m == plain.position_m);
    CHECK(measured.command_m == plain.command_m);
    CHECK(measured.channels[0].activations == plain.channels[0].activations);
    REQUIRE(measured.hook_effect_m.size() == 3u * measured.execution_steps());
    REQUIRE(measured.command_m.size() == 3u * measured.execution_steps());
    REQUIRE(measured.position_m.size() == 3u * measured.execution_steps());
    // The hook at 6 changes the command somewhere; the effect is the command minus the unhooked one.
    double moved = 0;
    for (double d : measured.hook_effect_m) moved += std::abs(d);
    CHECK(moved > 0);
    // Positions are of the states the heights are: z and the height above the table differ by the table's height.
    for (int t = 1; t < measured.execution_steps(); ++t)
        CHECK(measured.position_m[3 * t + 2] - measured.height_m[t] == doctest::Approx(measured.position_m[2] - measured.height_m[0]).epsilon(1e-4));
}

TEST_CASE("steer/runner: an evaluation file is byte-identical on 1 and 2 threads") {
    const sim::Suite suite = sim::Suite::named("goal");
    const std::vector<steer::Channel> channels = {channel(steer::SteerConcept::height, pid()),
                                                  channel(steer::SteerConcept::speed, pid())};
    steer::EvalInfo info;
    info.policy_folder = kModel;
    info.seeds = {0, 1};
    for (const steer::Channel& c : channels) info.sets.push_back({c.quantity, "set.json", {{0, 17}, {1, 200}, {3, 505}}});
    std::string files[2];
    for (int threads : {1, 2}) {
        steer::MethodRun run{"CTRL-STEER(PID)", &suite, steer::evaluate_steering(minivla(), suite, {0, 5}, info.seeds, steer::SteerPlan{channels}, threads)};
        files[threads - 1] = steer::eval_json(info, {run}).dump(1);
    }
    CHECK(files[0] == files[1]);
    const nlohmann::json j = nlohmann::json::parse(files[0]);
    CHECK(j["episodes"].size() == 4);
    CHECK(j["summary"][0]["tasks"].size() == 2);
    CHECK(j["episodes"][0]["trace"]["alpha_neurons"][0].size() == 6);  // both channels' neurons
}

TEST_CASE("steer/runner: an episode failing on a worker thread is rethrown on the caller, the same on 1, 2 and 4 threads") {
    // A controller that fails at step 3 of the episodes of seeds 2 and 3 (of 0-5): eval and
    // train-rl run their episodes through run_episodes, so this is their failure on a worker.
    class Failing final : public steer::Controller {
    public:
        explicit Failing(uint64_t seed) : seed_(seed) {}
        void reset() override {}
        bool control(const steer::ControlInput& input, std::span<float>) override {
            if (seed_ >= 2 && seed_ <= 3 && input.step == 3) interp::fail("controller of seed ", seed_, ": step 3 failed");
            return false;
        }

    private:
        uint64_t seed_;
    };
    const sim::Suite suite = sim::Suite::named("goal");
    const std::vector<steer::Channel> channels = {
        channel(steer::SteerConcept::height, [](int, uint64_t seed) { return std::make_unique<Failing>(seed); })};
    std::vector<steer::EpisodeKey> keys;
    for (uint64_t seed = 0; seed < 6; ++seed) keys.push_back({0, seed});
    for (int threads : {1, 2, 4}) {
        CAPTURE(threads);
        std::string message;
        try {
            steer::run_episodes(minivla(), suite, keys, steer::SteerPlan{channels}, threads);
        } catch (const interp::Error& e) {
            message = e.what();
        }
        CHECK(message == "controller of seed 2: step 3 failed");
    }
}
