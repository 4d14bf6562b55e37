// The scripted expert solves every task of every suite; bad policies fail measurably more.
// (The ≥ 95% figure over all 50 evaluation seeds is measured with `interp sim`; see bench/RESULTS.md.)
#include <doctest/doctest.h>

#include "src/sim/expert.h"
#include "src/sim/rollout.h"

using namespace interp::sim;

namespace {

int expert_successes(const Suite& suite, Env& env, const std::vector<int>& tasks, int seeds, ExpertParams params = {}) {
    int ok = 0;
    for (int t : tasks)
        for (int seed = 0; seed < seeds; ++seed) {
            Expert expert(suite.tasks[t], params);
            ok += run_episode(suite, suite.tasks[t], env, seed, [&](const Observation&) { return expert.act(env); }).success;
        }
    return ok;
}

std::vector<int> all_tasks(const Suite& s) {
    std::vector<int> t;
    for (size_t i = 0; i < s.tasks.size(); ++i) t.push_back(static_cast<int>(i));
    return t;
}

}  // namespace

TEST_CASE("sim.expert: succeeds on the first evaluation seeds of every task of every suite") {
    for (const std::string& name : Suite::names()) {
        Suite suite = Suite::named(name);
        Env env(*suite.scene);
        int n = static_cast<int>(suite.tasks.size()) * 2;
        CAPTURE(name);
        CHECK(expert_successes(suite, env, all_tasks(suite), 2) == n);
    }
}

TEST_CASE("sim.expert: random actions fail — carrying 15 cm higher under the shelf fails more than the expert") {
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    int random_ok = 0;
    for (size_t t = 0; t < suite.tasks.size(); ++t) {
        RandomPolicy random(t);
        random_ok += run_episode(suite, suite.tasks[t], env, 0, [&](const Observation&) { return random.act(); }).success;
    }
    CHECK(random_ok == 0);

    std::vector<int> shelf = {suite.task_index("red_cube_under_shelf")};
    ExpertParams high;
    high.height_offset = 0.15;
    int expert_ok = expert_successes(suite, env, shelf, 6);
    int high_ok = expert_successes(suite, env, shelf, 6, high);
    CHECK(expert_ok == 6);
    CHECK(high_ok <= 3);
}

TEST_CASE("sim.expert: with action noise it still mostly succeeds, and the noise is seeded") {
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    ExpertParams noisy;
    noisy.noise = 0.002;
    std::vector<int> tasks = {suite.task_index("red_cube_on_plate"), suite.task_index("open_drawer")};
    CHECK(expert_successes(suite, env, tasks, 3, noisy) >= 5);
    // Equal success counts would not show it: the same noise seed gives the same trajectory to the
    // bit, and another seed (or no noise) a different one.
    auto final_position = [&](ExpertParams params) {
        Expert expert(suite.tasks[tasks[0]], params);
        run_episode(suite, suite.tasks[tasks[0]], env, 1, [&](const Observation&) { return expert.act(env); });
        return env.ee_pos();
    };
    ExpertParams reseeded = noisy;
    reseeded.seed = 1;
    CHECK(final_position(noisy) == final_position(noisy));
    CHECK(final_position(noisy) != final_position(reseeded));
    CHECK(final_position(noisy) != final_position(ExpertParams{}));
}
