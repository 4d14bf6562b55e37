// The episode loop: what the policy sees, what the trace records, when an episode stops, and the
// demonstration lines of `interp sim --record`.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "src/sim/expert.h"
#include "src/sim/rollout.h"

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

namespace {

EpisodeResult episode(bool success, const std::vector<std::pair<double, double>>& height_speed) {
    EpisodeResult e;
    e.success = success;
    for (auto [height, speed] : height_speed) e.trace.push_back({height, speed, Action{}});
    return e;
}

}  // namespace

TEST_CASE("sim.rollout: the statistics pool every executed step, with the 95th percentile interpolated between ranks") {
    const EpisodeResult a = episode(true, {{0.10, 0}, {0.20, 10}, {0.30, 20}, {0.40, 30}});
    const EpisodeResult b = episode(false, {{0.50, 5}, {0.05, 5}});

    // Six heights sorted: 0.05 0.10 0.20 0.30 0.40 0.50. Rank 0.95 * 5 = 4.75: 0.40 + 0.75 * 0.10.
    // (Nearest rank would give 0.50, the 6th of 6.)
    const RolloutStats both = rollout_stats({&a, &b});
    CHECK(both.episodes == 2);
    CHECK(both.successes == 1);
    CHECK(both.success_rate == 0.5);
    CHECK(both.mean_steps == 3);
    CHECK(both.height_mean == doctest::Approx(1.55 / 6));
    CHECK(both.height_p95 == doctest::Approx(0.475));
    CHECK(both.height_max == 0.50);
    CHECK(both.speed_mean == doctest::Approx(70.0 / 6));  // cm/s; a long episode weighs more

    // Four heights: rank 0.95 * 3 = 2.85, so 0.30 + 0.85 * 0.10.
    const RolloutStats one = rollout_stats({&a});
    CHECK(one.success_rate == 1);
    CHECK(one.mean_steps == 4);
    CHECK(one.height_mean == doctest::Approx(0.25));
    CHECK(one.height_p95 == doctest::Approx(0.385));
    CHECK(one.height_max == 0.40);
    CHECK(one.speed_mean == doctest::Approx(15));

    const EpisodeResult single = episode(false, {{0.3, 2}});
    const RolloutStats s = rollout_stats({&single});
    CHECK(s.height_p95 == 0.3);
    CHECK(s.height_max == 0.3);
    CHECK(s.success_rate == 0);

    const RolloutStats none = rollout_stats({});
    CHECK(none.episodes == 0);
    CHECK(none.success_rate == 0);
    CHECK(none.height_p95 == 0);
    CHECK(none.speed_mean == 0);
}

TEST_CASE("sim.rollout: a suite evaluation runs tasks x seeds with a fresh policy each and sums up per task and per suite") {
    Suite suite = Suite::named("goal");
    const int lift = suite.task_index("lift_blue_cube"), drawer = suite.task_index("open_drawer");
    Env env(*suite.scene);
    std::vector<std::pair<std::string, uint64_t>> made, ended;
    std::vector<std::vector<Observation>> seen(1);
    auto make_policy = [&](const Task& task, uint64_t seed) -> Policy {
        made.emplace_back(task.name, seed);
        if (task.name == "open_drawer") return [](const Observation&) { return Action{}; };  // holds still: fails
        return [expert = Expert(task), &env](const Observation&) mutable { return expert.act(env); };
    };
    auto on_step = [&](const Task& task, uint64_t seed, const Observation& o, const Action&) {
        CHECK(made.back() == std::make_pair(task.name, seed));
        seen.back().push_back(o);
    };
    auto on_end = [&](const Task& task, uint64_t seed, const EpisodeResult& r) {
        ended.emplace_back(task.name, seed);
        CHECK(static_cast<size_t>(r.steps()) == seen.back().size());
        CHECK(r.success == task_success(task, env));  // the env still holds the episode's last state
        seen.emplace_back();
    };
    const SuiteEvaluation e = evaluate_suite(suite, env, {lift, drawer}, {4, 9}, make_policy, on_step, on_end);

    const std::vector<std::pair<std::string, uint64_t>> order = {
        {"lift_blue_cube", 4}, {"lift_blue_cube", 9}, {"open_drawer", 4}, {"open_drawer", 9}};
    CHECK(made == order);
    CHECK(ended == order);
    REQUIRE(e.tasks.size() == 2);
    CHECK(e.tasks[0].task == lift);
    CHECK(e.tasks[1].task == drawer);
    REQUIRE(e.tasks[0].episodes.size() == 2);
    CHECK(e.tasks[0].stats.success_rate == 1);
    CHECK(e.tasks[1].stats.success_rate == 0);
    CHECK(e.tasks[1].stats.mean_steps == suite.max_steps);
    CHECK(e.stats.episodes == 4);
    CHECK(e.stats.success_rate == 0.5);
    // The suite's figures pool the tasks' steps: the episodes' traces, as rollout_stats sees them.
    const RolloutStats pooled = rollout_stats({&e.tasks[0].episodes[0], &e.tasks[0].episodes[1], &e.tasks[1].episodes[0],
                                               &e.tasks[1].episodes[1]});
    CHECK(e.stats.height_mean == pooled.height_mean);
    CHECK(e.stats.height_p95 == pooled.height_p95);
    CHECK(e.stats.speed_mean == pooled.speed_mean);
    CHECK(e.stats.mean_steps == doctest::Approx((e.tasks[0].stats.mean_steps + e.tasks[1].stats.mean_steps) / 2));
    // Held still at the start posture, the tool stays at h0; the expert went down to the cube and up.
    CHECK(e.tasks[1].stats.height_max == doctest::Approx(0.20).epsilon(0.01));
    CHECK(e.tasks[0].stats.height_max > e.tasks[0].stats.height_mean);
    for (size_t i = 0; i < e.tasks[0].episodes[0].trace.size(); ++i)
        CHECK(e.tasks[0].episodes[0].trace[i].ee_height == seen[0][i].ee_height);

    CHECK_THROWS_AS(evaluate_suite(suite, env, {static_cast<int>(suite.tasks.size())}, {0}, make_policy), std::out_of_range);
}
