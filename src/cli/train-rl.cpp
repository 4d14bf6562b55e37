// interp train-rl: trains CTRL-STEER's RL steering controller (steer/rl.h) for one concept and
// neuron set on a task of a suite, or one task-agnostic controller for the whole suite (--task
// all), and writes it with its learning curve beside it. Parsing and printing only.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/steer-set.h"
#include "core/error.h"
#include "core/progress.h"
#include "steer/rl.h"

namespace interp::cli {

namespace {

struct Options {
    std::string policy, set, quantity, suite = "goal", task, out;
    steer::RlTrainParams params;
    bool no_pid_init = false, quiet = false;
};

void print_iteration(const steer::RlIteration& it, int iterations, const char* unit, double elapsed) {
    const double eta = it.iteration > 0 ? elapsed / it.iteration * (iterations - it.iteration) : 0.0;
    if (it.iteration == 0)
        std::fprintf(stderr, "warm start: %d PID episodes, success %5.1f%%, %s %.3f %s, alpha %.2f, imitation MSE %.4f\n",
                     it.episodes, 100.0 * it.success_rate, unit[0] == 'm' ? "height" : "speed", it.metric_mean, unit, it.alpha_mean,
                     it.imitation_mse);
    else
        std::fprintf(stderr,
                     "iteration %3d/%d  return %9.2f  success %5.1f%%  %s %.3f %s  alpha %5.2f  KL %.4f  clip %.2f  ETA %s\n",
                     it.iteration, iterations, it.return_mean, 100.0 * it.success_rate, unit[0] == 'm' ? "height" : "speed",
                     it.metric_mean, unit, it.alpha_mean, it.stats.approx_kl, it.stats.clip_fraction, format_duration(eta).c_str());
}

void run(Options o) {
    if (!std::filesystem::is_directory(o.policy)) usage_fail("--policy", "'", o.policy, "' is not a policy folder");
    const std::optional<steer::SteerConcept> quantity = steer::concept_from_name(o.quantity);
    if (!quantity) fail("--concept: '", o.quantity, "' is not a concept: height or speed");
    o.params.pid_init = !o.no_pid_init;
    const sim::Suite suite = sim::Suite::named(o.suite);
    const std::vector<int> tasks = selected_tasks(o.task == "all" ? "" : o.task, suite);
    const vla::VlaModel model(o.policy);
    model.check_suite(suite);
    const SteerSet set = steer_set_read(o.set, model);

    steer::RlMeta meta;
    meta.quantity = *quantity;
    meta.neurons = set.pairs();
    meta.policy_fingerprint = model.checkpoint().fingerprint();
    meta.suite = suite.name;
    meta.task = o.task == "all" ? "all" : suite.tasks[tasks[0]].name;
    const char* unit = *quantity == steer::SteerConcept::height ? "m" : "cm/s";
    const auto start = std::chrono::steady_clock::now();
    steer::train_rl_file(model, suite, tasks, meta, set.layers, set.neurons, o.params, o.out, [&](const steer::RlIteration& it) {
        if (!o.quiet)
            print_iteration(it, o.params.iterations, unit,
                            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    });
    std::printf("wrote %s and %s\n", o.out.c_str(), steer::rl_curve_path(o.out).c_str());
}

}  // namespace

void add_train_rl_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("train-rl", "Train CTRL-STEER's RL (PPO) steering controller for a neuron set on a task, "
                                               "or one for a whole suite");
    static Options o;
    cmd->add_option("--policy", o.policy, "Policy folder (models/minivla, or one interp train-policy wrote)")->required();
    cmd->add_option("--set", o.set, "Neuron set to steer (interp.neuron_set/1)")->required();
    cmd->add_option("--concept", o.quantity, "What it steers: height (reward h_t, m) or speed (reward s_t, cm/s)")->required();
    cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal or long")->capture_default_str();
    cmd->add_option("--task", o.task, "The task, by name or 0-based index, or all: one task-agnostic controller")->required();
    cmd->add_option("--lambda", o.params.lambda, "Weight of task success in the reward (the paper tries 100, 200, 500, 1000)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    cmd->add_flag("--no-pid-init", o.no_pid_init, "Start PPO from scratch instead of cloning the PID controller (the paper's ablation)");
    cmd->add_option("--seed", o.params.seed, "Seed of the networks' initialisation, exploration and minibatches")->capture_default_str();
    cmd->add_option("--iterations", o.params.iterations, "PPO iterations")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--episodes", o.params.episodes_per_iteration, "Episodes per iteration (training seeds 1000 and up)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--warm-episodes", o.params.imitation_episodes, "PID episodes the warm start imitates")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--threads", o.params.threads, "Episodes run side by side (the result does not depend on it)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("-o,--out", o.out, "The controller file to write (interp.rl/1); its learning curve goes beside it")->required();
    cmd->add_flag("-q,--quiet", o.quiet, "No per-iteration lines");
    cmd->footer(
        "\nExamples:\n"
        "  interp train-rl --policy models/minivla --set set.json --concept height --suite goal --task 0 --out rl.json\n"
        "  interp train-rl --policy models/minivla --set set.json --concept speed --suite goal --task all --lambda 200 --out rl.json\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller rl:rl.json --suite goal --task 0\n");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
