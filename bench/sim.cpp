// bench/sim: control steps per second of the simulator alone (physics + the end-effector
// controller), one core, for each suite, beside the floor: MuJoCo's bare mj_step along the same
// trajectory (5 physics steps of 10 ms per control step, the recorded servo set points).
//
// The expert first plays every task of a suite once (seed 0) and its actions are recorded; the
// timed part replays them through Env::step only, so neither the expert's planning nor the
// success predicates are counted. Median of `repeats` replays; the machine is shared, so compare
// within a row.
//
//   build/bench/sim [repeats=5]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "src/sim/expert.h"
#include "src/sim/rollout.h"
#include "src/core/provenance.h"

using namespace interp::sim;

namespace {

struct Episode {
    const Task* task;
    std::vector<Action> actions;
    std::vector<std::vector<double>> ctrl;  // the actuator inputs Env::step set for each action
};

}  // namespace

int main(int argc, char** argv) {
    int repeats = 5;
    CLI::App app("bench/sim: control steps per second of each suite's simulator, against MuJoCo's bare mj_step");
    app.add_option("REPEATS", repeats, "Runs per suite (the median is shown)")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    constexpr double kTarget = 2000;  // control steps per second per core (issue #8)
    std::printf("%-8s %7s %6s %8s | %16s %16s %9s | %9s\n", "suite", "bodies", "steps", "contacts", "physics only /s",
                "physics+ctrl /s", "ctrl cost", "vs 2000/s");
    for (const std::string& name : Suite::names()) {
        Suite suite = Suite::named(name);
        Env env(*suite.scene);
        std::vector<Episode> episodes;
        size_t steps = 0;
        double contacts = 0;
        for (const Task& task : suite.tasks) {
            Expert expert(task);
            Episode e{&task, {}, {}};
            run_episode(suite, task, env, 0, [&](const Observation&) { return expert.act(env); },
                        [&](const Observation&, const Action& a) {
                            const mjData* s = env.data();
                            if (!e.actions.empty()) e.ctrl.emplace_back(s->ctrl, s->ctrl + suite.scene->model()->nu);
                            e.actions.push_back(a);
                            contacts += s->ncon;
                        });
            e.ctrl.emplace_back(env.data()->ctrl, env.data()->ctrl + suite.scene->model()->nu);
            steps += e.actions.size();
            episodes.push_back(std::move(e));
        }
        auto replay = [&] {
            for (const Episode& e : episodes) {
                task_reset(*e.task, suite, env, 0);
                for (const Action& a : e.actions) env.step(a);
            }
        };
        // The resets are the same in both timings, and they are subtracted.
        auto resets = [&] {
            for (const Episode& e : episodes) task_reset(*e.task, suite, env, 0);
        };
        // The same trajectory without the controller: the recorded set points, the same gravity
        // compensation, MuJoCo stepping.
        auto physics = [&] {
            const mjModel* m = suite.scene->model();
            mjData* d = env.data();
            for (const Episode& e : episodes) {
                task_reset(*e.task, suite, env, 0);
                for (const auto& ctrl : e.ctrl) {
                    std::copy(ctrl.begin(), ctrl.end(), d->ctrl);
                    for (int i = 0; i < kPhysicsStepsPerControl; ++i) {
                        for (int j = 0; j < kArmJoints; ++j) d->qfrc_applied[suite.scene->arm_dof[j]] = d->qfrc_bias[suite.scene->arm_dof[j]];
                        mj_step(m, d);
                    }
                }
            }
        };
        double t_reset = bench::median_seconds(repeats, resets);
        double t_full = bench::median_seconds(repeats, replay) - t_reset;
        double t_physics = bench::median_seconds(repeats, physics) - t_reset;
        double full_rate = steps / t_full, physics_rate = steps / t_physics;
        std::printf("%-8s %7d %6zu %8.1f | %16.0f %16.0f %8.0f%% | %8.2f×\n", name.c_str(), suite.scene->model()->nbody,
                    steps, contacts / steps, physics_rate, full_rate, 100.0 * (t_full - t_physics) / t_full, full_rate / kTarget);
    }
    std::printf("(physics only: 5 mj_step of 10 ms per control step with the recorded set points; physics+ctrl:\n"
                " Env::step, the IK solve included; ctrl cost: the controller's share of physics+ctrl)\n");
}
