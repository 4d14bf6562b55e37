// The episode loop: what the policy sees, what the trace records, when an episode stops, and the
// demonstration lines of `interp sim --record`.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "sim/expert.h"
#include "sim/rollout.h"

using namespace interp::sim;

TEST_CASE("sim.rollout: the expert's episode stops at success and the trace holds what the policy saw and did") {
    Suite suite = Suite::named("goal");
    const Task& task = suite.tasks[suite.task_index("lift_blue_cube")];
    Env env(*suite.scene);
    Expert expert(task);
    std::vector<Observation> seen;
    std::vector<Action> chosen, observed;
    const EpisodeResult r = run_episode(
        suite, task, env, 3,
        [&](const Observation& o) {
            seen.push_back(o);
            chosen.push_back(expert.act(env));
            return chosen.back();
        },
        [&](const Observation& o, const Action& a) {
            CHECK(o.step == static_cast<int>(observed.size()));
            observed.push_back(a);
        });
    REQUIRE(r.success);
    CHECK(task_success(task, env));
    REQUIRE(r.steps() < suite.max_steps);
    REQUIRE(r.trace.size() == seen.size());
    REQUIRE(observed.size() == seen.size());
    for (size_t i = 0; i < seen.size(); ++i) {
        CAPTURE(i);
        CHECK(seen[i].step == static_cast<int>(i));
        CHECK(r.trace[i].ee_height == seen[i].ee_height);
        CHECK(r.trace[i].speed_cm_s == seen[i].speed_cm_s);
        CHECK(r.trace[i].action.dz == chosen[i].dz);
        CHECK(r.trace[i].action.gripper == chosen[i].gripper);
        CHECK(observed[i].dx == chosen[i].dx);
    }
    // The cube was lifted: the tool went down to it and came back up.
    double lowest = 1;
    for (const StepRecord& s : r.trace) lowest = std::min(lowest, s.ee_height);
    CHECK(lowest < 0.06);
    CHECK(r.trace.front().ee_height == doctest::Approx(0.20).epsilon(0.01));  // the start posture
    CHECK(r.trace.back().ee_height > lowest + 0.05);

    // The same seed and policy give the same episode.
    Expert again(task);
    const EpisodeResult r2 = run_episode(suite, task, env, 3, [&](const Observation&) { return again.act(env); });
    REQUIRE(r2.steps() == r.steps());
    for (size_t i = 0; i < r.trace.size(); ++i) CHECK(r2.trace[i].ee_height == r.trace[i].ee_height);
}

TEST_CASE("sim.rollout: a policy that never solves the task runs the suite's max_steps, and height and speed follow its moves") {
    Suite suite = Suite::named("object");
    const Task& task = suite.tasks[0];
    Env env(*suite.scene);
    Action down;
    down.dz = -0.01;  // 1 cm per 50 ms step: 20 cm/s
    const EpisodeResult r = run_episode(suite, task, env, 0, [&](const Observation&) { return down; });
    CHECK_FALSE(r.success);
    REQUIRE(r.steps() == suite.max_steps);
    CHECK(r.trace[0].speed_cm_s < 1);  // at rest after the reset
    for (int i = 1; i < 10; ++i) CHECK(r.trace[i].ee_height < r.trace[i - 1].ee_height);
    CHECK(r.trace[10].speed_cm_s == doctest::Approx(20).epsilon(0.15));
    CHECK(r.trace.back().ee_height < 0.02);  // at the floor of the workspace
    CHECK(r.trace.back().speed_cm_s < 1);
}

TEST_CASE("sim.rollout: a demonstration line holds the suite, task, seed, step, instruction, observation and action") {
    Suite suite = Suite::named("goal");
    const Task& task = suite.tasks[suite.task_index("lift_blue_cube")];
    Env env(*suite.scene);
    task_reset(task, suite, env, 5);
    Action a;
    a.dx = 0.01, a.dy = -0.005, a.dz = 0.002, a.gripper = 1;
    env.step(a);
    const Observation o = env.observe();
    const std::string line = demonstration_line(suite, task, 5, o, a);
    REQUIRE(line.back() == '\n');
    CHECK(line.find('\n') == line.size() - 1);
    const auto j = nlohmann::json::parse(line);
    CHECK(j["suite"] == "goal");
    CHECK(j["task"] == "lift_blue_cube");
    CHECK(j["seed"] == 5);
    CHECK(j["step"] == 1);
    CHECK(j["instruction"] == "pick up the blue cube");
    CHECK(j["action"] == nlohmann::json({0.01, -0.005, 0.002, 1.0}));
    CHECK(j["observation"]["ee_pos"][2].get<double>() == o.ee_pos[2]);
    CHECK(j["observation"]["speed_cm_s"].get<double>() == o.speed_cm_s);
    CHECK(j["observation"]["gripper_opening"].get<double>() == o.gripper_opening);
    REQUIRE(j["observation"]["objects"].contains("blue_cube"));
    for (const ObjectPose& p : o.objects) CHECK(j["observation"]["objects"][p.name]["pos"][0].get<double>() == p.pos[0]);
}
