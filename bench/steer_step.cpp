// bench/steer_step: the time split of a steered control step (issue #14: a controller's cost per
// step under 2% of the policy forward; the paper reports about +8% for PID and +12% for RL on
// OpenVLA-7B). Whole episodes of a suite on one thread with each controller — none, static,
// PID, and an RL controller of the shape `interp train-rl` makes for the set (its weights do not
// change its cost) — steering a set of k neurons; per execution step, the policy's forward
// passes, the controller, and the simulation with the next observation, as the runner times them
// (steer/runner.h). The floor of the controller's share is 0; the ratio to the forward is the figure.
// Medians over repeats. Not a test.
//
//   build/bench/steer_step [POLICY_DIR] [--suite S] [--seeds N] [--neurons K] [--repeats R]
//   (defaults: models/minivla, goal, 1 seed per task, k = 10 neurons of the last layer, 3 repeats)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "src/steer/eval-file.h"
#include "src/steer/rl.h"
#include "src/vla/policy.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::model;

namespace {

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    std::string dir = "models/minivla", suite_name = "goal";
    int seeds = 1, k = 10, repeats = 3;
    CLI::App app("bench/steer_step: a steered control step's time split into policy, controller and simulation");
    app.add_option("POLICY_DIR", dir, "Policy folder")->capture_default_str();
    app.add_option("--suite", suite_name, "Suite")->capture_default_str();
    app.add_option("--seeds", seeds, "Seeds per task")->capture_default_str();
    app.add_option("--neurons", k, "Neurons steered (the last layer's first k)")->capture_default_str();
    app.add_option("--repeats", repeats, "Runs (the median is shown)")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    const vla::VlaModel model(dir);
    const sim::Suite suite = sim::Suite::named(suite_name);
    model.check_suite(suite);
    const LlamaConfig& c = model.checkpoint().config();
    std::vector<int> tasks;
    for (size_t t = 0; t < suite.tasks.size(); ++t) tasks.push_back(static_cast<int>(t));
    std::vector<uint64_t> seed_list;
    for (int s = 0; s < seeds; ++s) seed_list.push_back(static_cast<uint64_t>(s));

    steer::RlPolicy rl;
    rl.trainer = std::make_shared<steer::PpoTrainer>(3 * k + 1, k, steer::PpoConfig{}, 0);
    const steer::PidParams pid;
    const struct {
        const char* name;
        steer::ControllerMaker make;
    } controllers[] = {
        {"none", [](int, uint64_t) { return std::make_unique<steer::NoSteering>(); }},
        {"static 10", [](int, uint64_t) { return std::make_unique<steer::StaticController>(10.0); }},
        {"PID", [pid](int, uint64_t) { return std::make_unique<steer::PidController>(pid); }},
        {"RL (PPO actor 64-64)", steer::rl_controller_maker(rl)},
    };
    std::printf("steer_step: %s (%lld layers, d_model %lld, d_ff %lld), %s suite, %d episodes per repeat, k = %d neurons, "
                "1 thread, median of %d\n",
                dir.c_str(), static_cast<long long>(c.n_layers), static_cast<long long>(c.d_model), static_cast<long long>(c.d_ff),
                suite.name.c_str(), static_cast<int>(tasks.size()) * seeds, k, repeats);
    std::printf("%-22s %12s %14s %12s %12s %16s\n", "controller", "steps", "policy ms", "ctrl us", "sim ms", "ctrl / policy");
    for (const auto& ctl : controllers) {
        steer::Channel channel;
        channel.quantity = steer::SteerConcept::height;
        for (int i = 0; i < k; ++i) channel.neurons.push_back({c.n_layers - 1, i});
        channel.make_controller = ctl.make;
        std::vector<double> policy, control, simulation;
        int64_t steps = 0;
        for (int r = 0; r < repeats; ++r) {
            const steer::TimeSplit t = steer::time_split(steer::evaluate_steering(model, suite, tasks, seed_list, steer::SteerPlan{{channel}}, 1));
            policy.push_back(t.policy_ms), control.push_back(t.controller_ms), simulation.push_back(t.sim_ms);
            steps = t.steps;
        }
        const double p = median(policy), q = median(control), s = median(simulation);
        std::printf("%-22s %12lld %14.3f %12.2f %12.3f %15.2f%%\n", ctl.name, static_cast<long long>(steps), p, 1e3 * q, s,
                    100.0 * q / p);
    }
    std::printf("budget: a controller's share under 2%% of the policy forward (CTRL-STEER on OpenVLA-7B: +8%% PID, +12%% RL)\n");
    return 0;
}
