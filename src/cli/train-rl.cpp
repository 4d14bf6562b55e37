// interp train-rl: trains CTRL-STEER's RL steering controller (steer/rl.h) for one concept and
// neuron set on a task of a suite, or one task-agnostic controller for the whole suite (--task
// all), and writes it with its learning curve beside it. Parsing and printing only.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"
#include "src/steer/rl.h"
#include "src/steer/selection.h"

namespace interp::cli {

namespace {

struct Options {
    std::string policy, set, quantity, suite = "goal", suite_file, task, out;
    vla::OpenVlaOptions openvla;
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

// --task each: one controller per task, OUT's name with the task's before the extension.
std::string per_task_path(const std::string& out, const std::string& task) {
    const std::filesystem::path p(out);
    return (p.parent_path() / cat(p.stem().string(), "-", task, p.extension().string())).string();
}

void run(Options o) {
    if (!std::filesystem::is_directory(o.policy)) usage_fail("--policy", "'", o.policy, "' is not a policy folder");
    const bool each = o.task == "each";
    if (!each && dist::ranks() > 1)
        usage_fail("--task", "one controller trains in one process: start it without mpirun, or train one per task across "
                             "the ranks with --task each");
    o.params.pid_init = !o.no_pid_init;
    std::optional<steer::SteerConcept> quantity;
    sim::Suite suite;
    std::vector<int> tasks;
    std::unique_ptr<vla::PolicyModel> model;
    steer::SteerSet set;
    // Every rank reads the policy and the set at the same paths; a failure on any is said once.
    dist::collective([&] {
        quantity = steer::concept_from_name(o.quantity);
        if (!quantity) usage_fail("--concept", "'", o.quantity, "' is not a concept: height or speed");
        suite = sim::Suite::chosen(o.suite, o.suite_file);
        tasks = steer::selected_tasks(o.task == "all" || each ? "" : o.task, suite);
        // Each rank runs every episode of its controllers' batches itself (--task each shares out
        // controllers, not episodes): the warm start's or an iteration's, --threads at a time.
        const int batch = std::max(o.params.episodes_per_iteration, o.params.pid_init ? o.params.imitation_episodes : 0);
        model = vla::policy_open(o.policy, o.openvla, threads_each(std::min(o.params.threads, batch)));
        model->check_suite(suite);
        set = steer::steer_set_read(o.set, *model);
    });

    steer::RlMeta meta;
    meta.quantity = *quantity;
    meta.neurons = set.neurons;
    meta.policy_fingerprint = model->checkpoint().fingerprint();
    meta.suite = suite.name;
    if (each) {
        std::vector<steer::RlJob> jobs;
        for (int t : tasks) {
            meta.task = suite.tasks[t].name;
            jobs.push_back({{t}, meta, per_task_path(o.out, meta.task)});
        }
        UnitProgress progress(cat("train-rl ", suite.name, " ", o.quantity, " (a controller per task)"), jobs.size(),
                              steer::rl_job_episodes(o.params), "controllers", o.quiet || !dist::is_root());
        steer::train_rl_jobs(*model, suite, jobs, o.params, &progress);
        progress.finish();
        if (dist::is_root())
            for (const steer::RlJob& job : jobs) std::printf("wrote %s and %s\n", job.path.c_str(), steer::rl_curve_path(job.path).c_str());
        return;
    }
    meta.task = o.task == "all" ? "all" : suite.tasks[tasks[0]].name;
    const char* unit = *quantity == steer::SteerConcept::height ? "m" : "cm/s";
    const auto start = std::chrono::steady_clock::now();
    steer::train_rl_file(*model, suite, tasks, meta, o.params, o.out, [&](const steer::RlIteration& it) {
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
    add_openvla_options(cmd, o.openvla, "With an OpenVLA --policy");
    cmd->add_option("--policy", o.policy, "Policy folder (models/minivla, one interp train-policy wrote, or an OpenVLA checkpoint)")->required();
    cmd->add_option("--set", o.set, "Neuron set to steer (interp.neuron_set/1)")->required();
    cmd->add_option("--concept", o.quantity, "What it steers: height (reward h_t, m) or speed (reward s_t, cm/s)")->required();
    auto* suite = cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal or long")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)")->excludes(suite);
    cmd->add_option("--task", o.task, "The task, by name or 0-based index; all: one task-agnostic controller; each: one "
                                      "controller per task, OUT-TASK.json (under mpirun, tasks on different ranks)")
        ->required();
    cmd->add_option("--lambda", o.params.lambda, "Weight of task success in the reward (the paper tries 100, 200, 500, 1000)")
        ->capture_default_str()
        ->check(non_negative());
    cmd->add_flag("--no-pid-init", o.no_pid_init, "Start PPO from scratch instead of cloning the PID controller (the paper's ablation)");
    cmd->add_option("--seed", o.params.seed, "Seed of the networks' initialisation, exploration and minibatches")->capture_default_str();
    cmd->add_option("--iterations", o.params.iterations, "PPO iterations")->capture_default_str()->check(positive());
    cmd->add_option("--episodes", o.params.episodes_per_iteration, "Episodes per iteration (training seeds 1000 and up)")
        ->capture_default_str()
        ->check(positive());
    cmd->add_option("--warm-episodes", o.params.imitation_episodes, "PID episodes the warm start imitates")
        ->capture_default_str()
        ->check(positive());
    add_threads_option(cmd, o.params.threads, "Episodes run side by side");
    cmd->add_option("-o,--out", o.out, "The controller file to write (interp.rl/1); its learning curve goes beside it")
        ->required()
        ->check(output_path(Output::file));
    cmd->add_flag("-q,--quiet", o.quiet, "No per-iteration lines");
    cmd->footer(
        "\nExamples:\n"
        "  interp train-rl --policy models/minivla --set set.json --concept height --suite goal --task 0 --out rl.json\n"
        "  interp train-rl --policy models/minivla --set set.json --concept speed --suite goal --task all --lambda 200 --out rl.json\n"
        "  mpirun -n 4 interp train-rl --policy models/minivla --set set.json --concept height --suite goal --task each --out rl.json\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller rl:rl.json --suite goal --task 0\n");
    cmd->callback([] {
        o.params.threads = thread_count(o.params.threads);
        run(o);
    });
}

}  // namespace interp::cli
