// interp tune-pid: chooses CTRL-STEER's PID gains for one neuron set, concept, policy and suite by
// a stated random search on training seeds (steer/pid-tune.h), and writes them as the file
// `interp eval --controller pid:FILE` steers with. Parsing and printing only.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"
#include "src/steer/pid-tune.h"
#include "src/steer/rl.h"
#include "src/steer/selection.h"

namespace interp::cli {

namespace {

struct Options {
    std::string policy, set, quantity, suite = "goal", suite_file, task, seeds = "1000-1003", out;
    vla::OpenVlaOptions openvla;
    steer::PidTuneParams params;
    bool quiet = false;
};

void run(const Options& o) {
    if (!std::filesystem::is_directory(o.policy)) usage_fail("--policy", "'", o.policy, "' is not a policy folder");
    const auto quantity = steer::concept_from_name(o.quantity);
    if (!quantity) usage_fail("--concept", "'", o.quantity, "' is not a concept: height or speed");
    const IndexRange range = parse_range("--seeds", o.seeds);
    if (range.begin < static_cast<int64_t>(steer::kFirstTrainingSeed))
        fail("--seeds: '", o.seeds, "': tune on training seeds (1000 and up), so that the evaluation seeds 0-49 stay unseen");
    std::vector<uint64_t> seeds;
    for (int64_t s = range.begin; s < range.end; ++s) seeds.push_back(static_cast<uint64_t>(s));
    const sim::Suite suite = sim::Suite::chosen(o.suite, o.suite_file);
    const std::vector<int> tasks = steer::selected_tasks(o.task, suite);
    const auto model = vla::policy_open(o.policy, o.openvla, dist::cores_per_unit(static_cast<int64_t>(tasks.size() * seeds.size()), o.params.threads));
    model->check_suite(suite);
    const steer::SteerSet set = steer::steer_set_read(o.set, *model);

    UnitProgress progress(cat("tune-pid ", suite.name, " ", o.quantity), o.params.candidates, tasks.size() * seeds.size(), "candidates",
                          o.quiet);
    std::vector<std::vector<std::string>> table = {{"#", "K_P", "K_I", "K_D", "SR (%)", "tracking error", "J"}};
    auto row = [](size_t i, const steer::PidCandidate& c) {
        char buf[6][32];
        std::snprintf(buf[0], 32, "%.4g", c.gains.kp);
        std::snprintf(buf[1], 32, "%.4g", c.gains.ki);
        std::snprintf(buf[2], 32, "%.4g", c.gains.kd);
        std::snprintf(buf[3], 32, "%.1f", 100 * c.success);
        std::snprintf(buf[4], 32, "%.3f", c.tracking_error);
        std::snprintf(buf[5], 32, "%+.3f", c.objective);
        return std::vector<std::string>{cat(i), buf[0], buf[1], buf[2], buf[3], buf[4], buf[5]};
    };
    size_t done = 0;
    const steer::PidTuning tuning = steer::tune_pid(*model, suite, tasks, seeds, *quantity, set.neurons, o.params,
                                                    [&](const steer::PidCandidate& c) {
                                                        table.push_back(row(done++, c));
                                                    },
                                                    &progress);
    progress.finish();
    json_write_file(o.out, steer::pid_tuning_json(tuning));
    std::printf("%d candidates on %d episodes each (%s, %s, seeds %s); J = success rate - relative tracking error:\n",
                o.params.candidates, tuning.episodes, suite.name.c_str(), tuning.task.c_str(), o.seeds.c_str());
    print_aligned(table, 2);
    const steer::PidCandidate& best = tuning.candidates[tuning.best];
    std::printf("\nbest: #%zu  K_P %.4g  K_I %.4g  K_D %.4g  (J %+.3f; the paper's gains: J %+.3f)\nwrote %s\n", tuning.best,
                best.gains.kp, best.gains.ki, best.gains.kd, best.objective, tuning.candidates[0].objective, o.out.c_str());
    if (best.success == 0)
        warn("tune-pid: no candidate succeeded in any episode, so the best was chosen by tracking alone; "
             "its gains may steer well and still fail every task");
}

}  // namespace

void add_tune_pid_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("tune-pid", "Choose PID gains for a neuron set by a stated random search on training seeds "
                                               "(for eval --controller pid:FILE)");
    static Options o;
    cmd->add_option("--policy", o.policy, "Policy folder (models/minivla, one interp train-policy wrote, or an OpenVLA checkpoint)")->required();
    cmd->add_option("--set", o.set, "Neuron set to steer (interp.neuron_set/1)")->required();
    cmd->add_option("--concept", o.quantity, "What the set steers: height or speed")->required();
    auto* suite = cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal or long")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1)")->excludes(suite);
    cmd->add_option("--task", o.task, "One task, by name or 0-based index (default: every task)");
    cmd->add_option("--seeds", o.seeds, "Training seeds A-B (1000 and up) every candidate runs")->capture_default_str();
    cmd->add_option("--candidates", o.params.candidates, "Gains tried: the paper's, then drawn at random")
        ->capture_default_str()
        ->check(positive());
    cmd->add_option("--seed", o.params.seed, "Seed of the random search (recorded)")->capture_default_str();
    cmd->add_option("--window", o.params.window, "Steps the PID integral sums over")->capture_default_str()->check(positive());
    cmd->add_option("--alpha-max", o.params.hi, "alpha's ceiling (its floor is 0)")->capture_default_str()->check(non_negative());
    add_threads_option(cmd, o.params.threads, "Episodes run side by side");
    add_openvla_options(cmd, o.openvla, "With an OpenVLA --policy");
    cmd->add_option("-o,--out", o.out, "The tuned gains and every candidate tried (interp.pid/1)")->required()->check(output_path(Output::file));
    cmd->add_flag("-q,--quiet", o.quiet, "No progress bar");
    cmd->footer(
        "\nThe search: candidate 0 is the paper's gains (K_P 4, K_I 0.5, K_D 1); the others are drawn log-uniform around\n"
        "the concept's error scale (0.1 m, 10 cm/s) and alpha's ceiling, K_I and K_D each set to 0 in a quarter of the\n"
        "draws (so P, PI and PD controllers are tried too). Each steers every (task, seed) episode; the\n"
        "highest J = success rate - mean min(1, |c - c*| / |c*|) wins.\n"
        "\nExample:\n"
        "  interp tune-pid --policy models/minivla --set set.json --concept height --suite goal --out pid-goal.json\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller pid:pid-goal.json --suite goal\n");
    cmd->callback([] {
        o.params.threads = thread_count(o.params.threads);
        run(o);
    });
}

}  // namespace interp::cli
