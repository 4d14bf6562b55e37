// interp eval: headless evaluation of neuron sets by closed-loop steering (src/steer): the
// embedded policy acts in a suite while a controller (none, static, PID or a trained RL
// controller) sets the activations of a set's neurons at every step; prints the CTRL-STEER metrics
// per method and writes them, with every episode's traces, as interp.eval/1. --paper-table runs
// every method of the paper's Tables 2 and 3 for both concepts. Parsing and printing only.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"
#include "src/steer/eval-file.h"
#include "src/steer/paper-table.h"
#include "src/steer/rl.h"
#include "src/steer/runner.h"
#include "src/steer/selection.h"
#include "src/vla/policy-model.h"

namespace interp::cli {

namespace {

// --paper-table's RL budget per controller: 10 PPO iterations of 8 episodes after a warm start of
// 8 PID episodes. A suite trains one controller per task and concept (twice that with
// --ablation), and its whole table must stay within the hour on two cores (bench/RESULTS.md).
steer::RlTrainParams paper_rl_defaults() {
    steer::RlTrainParams p;
    p.iterations = 10;
    p.episodes_per_iteration = 8;
    p.imitation_episodes = 8;
    return p;
}

struct Options {
    std::string policy, suite = "goal", suite_file, task, seeds = "0-19", out, unnorm_key;
    std::vector<std::string> sets, concepts, controllers;
    steer::PidParams pid;
    steer::RlTrainParams rl = paper_rl_defaults();
    bool rl_per_suite = false, ablation = false;
    int threads = 2;
    bool timings = false, quiet = false, paper_table = false, center_crop = false;
};

// A --controller value: none, static:C, pid or rl:PATH. A controller, concept or seed range that
// does not exist is bad input (one line, exit 1), like a set that does not fit the model.
struct ControllerSpec {
    enum Kind { none, fixed, pid, rl } kind = none;
    double c = 0;
    std::string path;
};

ControllerSpec parse_controller(const std::string& text) {
    ControllerSpec s;
    if (text == "none") return s;
    if (text == "pid") return s.kind = ControllerSpec::pid, s;
    if (text.rfind("static:", 0) == 0) {
        s.kind = ControllerSpec::fixed;
        try {
            size_t used = 0;
            s.c = std::stod(text.substr(7), &used);
            if (used == text.size() - 7 && std::isfinite(s.c)) return s;
        } catch (const std::exception&) {
        }
        fail("--controller: '", text, "': static:C needs a number C, e.g. static:10");
    }
    if (text.rfind("rl:", 0) == 0 && text.size() > 3) return s.kind = ControllerSpec::rl, s.path = text.substr(3), s;
    fail("--controller: '", text, "' is not a controller: none, static:C, pid or rl:PATH");
}

// The method's name as the paper's tables print it (an RL controller's from its file).
std::string method_name(const ControllerSpec& s, const steer::RlPolicy* rl = nullptr) {
    switch (s.kind) {
        case ControllerSpec::none: return "unsteered";
        case ControllerSpec::fixed: return cat("C=", s.c);
        case ControllerSpec::pid: return "CTRL-STEER(PID)";
        case ControllerSpec::rl: return rl && !rl->meta.pid_init ? "RL (no PID init)" : "CTRL-STEER(RL)";
    }
    return "";
}

steer::ControllerMaker controller_maker(const ControllerSpec& s, const steer::PidParams& pid, const steer::RlPolicy* rl) {
    switch (s.kind) {
        case ControllerSpec::none: return [](int, uint64_t) { return std::make_unique<steer::NoSteering>(); };
        case ControllerSpec::fixed: return [c = s.c](int, uint64_t) { return std::make_unique<steer::StaticController>(c); };
        case ControllerSpec::pid: return [pid](int, uint64_t) { return std::make_unique<steer::PidController>(pid); };
        case ControllerSpec::rl: return steer::rl_controller_maker(*rl);
    }
    return {};
}

// An RL controller file for this channel: trained for its concept, set and policy, and for the
// suite and task evaluated (a per-task controller steers its own task only).
steer::RlPolicy rl_for(const ControllerSpec& spec, steer::SteerConcept quantity, const steer::SteerSet& set, const vla::PolicyModel& model,
                       const std::vector<const sim::Suite*>& suites, const std::string& task) {
    steer::RlPolicy rl = steer::rl_load(spec.path);
    steer::rl_check_fit(rl, quantity, set.neurons, model.checkpoint().fingerprint());
    for (const sim::Suite* suite : suites) {
        if (suite->name != rl.meta.suite)
            fail(spec.path, ": trained on the ", rl.meta.suite, " suite, not ", suite->name, "; train one with interp train-rl --suite ",
                 suite->name);
        if (rl.meta.task != "all" && (task.empty() || suite->tasks[suite->task_index(task)].name != rl.meta.task))
            fail(spec.path, ": trained on task ", rl.meta.task, " alone; evaluate it with --task ", rl.meta.task,
                 ", or train one for the whole suite with --task all");
    }
    return rl;
}

std::vector<uint64_t> parse_seeds(const std::string& text) {
    const IndexRange range = parse_range("--seeds", text);
    if (range.end > 1000)
        fail("--seeds: '", text, "': seeds 1000 and up are the policy's training seeds; evaluate on 0-999 (0-49 are the evaluation seeds)");
    std::vector<uint64_t> seeds;
    for (int64_t s = range.begin; s < range.end; ++s) seeds.push_back(static_cast<uint64_t>(s));
    return seeds;
}

void check_usage(const Options& o, const std::vector<ControllerSpec>& specs) {
    if (!std::filesystem::is_directory(o.policy)) usage_fail("--policy", "'", o.policy, "' is not a policy folder");
    if (o.sets.empty()) usage_fail("--set", "give the neuron set to steer (interp filter writes one)");
    if (o.concepts.size() != o.sets.size())
        usage_fail("--concept", "give one --concept per --set (", o.concepts.size(), " concepts for ", o.sets.size(), " sets)");
    for (const std::string& c : o.concepts)
        if (!steer::concept_from_name(c)) fail("--concept: '", c, "' is not a concept: height or speed");
    if (specs.size() != 1 && specs.size() != o.sets.size())
        usage_fail("--controller", "give one controller, or one per --set (", specs.size(), " for ", o.sets.size(), " sets)");
    if (o.sets.size() > 1)
        for (const ControllerSpec& s : specs)
            if (s.kind == ControllerSpec::none)
                usage_fail("--controller", "'none' steers nothing: it cannot be combined with other concepts");
}

struct Steering {
    std::vector<steer::Channel> channels;
    steer::EvalInfo info;
    std::string method;
};

Steering steering(const Options& o, const vla::PolicyModel& model, const std::vector<ControllerSpec>& specs,
                  const std::vector<uint64_t>& seeds, const std::vector<const sim::Suite*>& suites) {
    Steering s;
    s.info.policy_folder = std::filesystem::absolute(model.dir()).lexically_normal().string();
    s.info.policy_fingerprint = model.checkpoint().fingerprint();
    s.info.seeds = seeds;
    s.info.timings = o.timings;
    for (size_t i = 0; i < o.sets.size(); ++i) {
        const steer::SteerSet set = steer::steer_set_read(o.sets[i], model);
        const ControllerSpec& spec = specs.size() == 1 ? specs[0] : specs[i];
        steer::Channel& c = s.channels.emplace_back();
        c.quantity = *steer::concept_from_name(o.concepts[i]);
        c.neurons = set.neurons;
        std::optional<steer::RlPolicy> rl;
        if (spec.kind == ControllerSpec::rl) rl = rl_for(spec, c.quantity, set, model, suites, o.task);
        c.make_controller = controller_maker(spec, o.pid, rl ? &*rl : nullptr);
        s.info.sets.push_back({c.quantity, o.sets[i], set.neurons});
        s.method += (i ? " + " : "") + method_name(spec, rl ? &*rl : nullptr);
    }
    return s;
}

void print_table(const std::vector<steer::MethodRun>& runs) {
    std::printf("%s  %s  %s  %s  %s  %s  %s  %s  %s\n", pad("suite", 8).c_str(), pad("method", 22).c_str(), pad("SR", 6).c_str(),
                pad("height (m)", 15).c_str(), pad("p95 (m)", 15).c_str(), pad("AAT (m·s)", 15).c_str(),
                pad("speed (cm/s)", 13).c_str(), pad("SAT (cm/s)", 13).c_str(), "ms/step policy+ctrl+sim");
    for (const steer::MethodRun& run : runs) {
        const steer::MetricsSummary s = steer::summarize_run(run);
        const steer::TimeSplit t = steer::time_split(run.episodes);
        char sr[16], times[64];
        std::snprintf(sr, sizeof sr, "%5.1f%%", 100.0 * s.success_rate);
        std::snprintf(times, sizeof times, "%.3f + %.4f + %.3f", t.policy_ms, t.controller_ms, t.sim_ms);
        std::printf("%s  %s  %s  %s  %s  %s  %s  %s  %s\n", pad(run.suite->name, 8).c_str(), pad(run.method, 22).c_str(), sr,
                    pad(steer::format_mean_std(s.height_mean, 3), 15).c_str(), pad(steer::format_mean_std(s.height_p95, 3), 15).c_str(),
                    pad(steer::format_mean_std(s.aat, 3), 15).c_str(), pad(steer::format_mean_std(s.speed_mean, 1), 13).c_str(),
                    pad(steer::format_mean_std(s.sat, 1), 13).c_str(), times);
    }
}

// A table of the paper's layout from the summaries of the eval files of one concept.
void print_paper_table(const std::vector<steer::EvalFile>& files, const std::string& quantity) {
    const bool height = quantity == "height";
    std::printf("\n%s steering (%s)\n", height ? "Height" : "Speed", height ? "CTRL-STEER Table 2" : "CTRL-STEER Table 3");
    if (height)
        std::printf("%s  %s  %s  %s  %s  %s\n", pad("suite", 8).c_str(), pad("method", 18).c_str(), pad("Height (m)", 15).c_str(),
                    pad("95th percentile", 15).c_str(), pad("AAT (m·s)", 15).c_str(), "SR (%)");
    else
        std::printf("%s  %s  %s  %s  %s\n", pad("suite", 8).c_str(), pad("method", 18).c_str(), pad("Speed (cm/s)", 15).c_str(),
                    pad("SAT (cm/s)", 15).c_str(), "SR (%)");
    for (const steer::EvalFile& file : files) {
        if (file.concept_name != quantity) continue;
        for (const steer::EvalSummaryRow& row : file.summary) {
            const steer::MetricsSummary& m = row.metrics;
            char sr[16];
            std::snprintf(sr, sizeof sr, "%6.2f", 100.0 * m.success_rate);
            if (height)
                std::printf("%s  %s  %s  %s  %s  %s\n", pad(row.suite, 8).c_str(), pad(row.method, 18).c_str(),
                            pad(steer::format_mean_std(m.height_mean, 3), 15).c_str(),
                            pad(steer::format_mean_std(m.height_p95, 3), 15).c_str(), pad(steer::format_mean_std(m.aat, 3), 15).c_str(), sr);
            else
                std::printf("%s  %s  %s  %s  %s\n", pad(row.suite, 8).c_str(), pad(row.method, 18).c_str(),
                            pad(steer::format_mean_std(m.speed_mean, 2), 15).c_str(), pad(steer::format_mean_std(m.sat, 2), 15).c_str(), sr);
        }
    }
}

void run_paper_table(const Options& o) {
    if (!std::filesystem::is_directory(o.policy)) usage_fail("--policy", "'", o.policy, "' is not a policy folder");
    if (o.sets.size() != 1) usage_fail("--set", "--paper-table steers one neuron set (the motion set) for both concepts");
    if (o.out.empty()) usage_fail("--out", "--paper-table writes a folder: give --out DIR");
    if (!o.suite_file.empty()) usage_fail("--suite-file", "--paper-table runs the named suites (--suite NAME or all)");
    if (!o.concepts.empty() || !o.controllers.empty() || !o.task.empty())
        usage_fail("--paper-table", "runs every concept, controller and task itself: leave out --concept, --controller and --task");
    std::vector<uint64_t> seeds;
    std::vector<sim::Suite> suites;
    std::unique_ptr<vla::PolicyModel> model;
    steer::PaperTableJob job;
    dist::collective([&] {
        seeds = parse_seeds(o.seeds);
        const std::vector<std::string> names = o.suite == "all" ? sim::Suite::names() : std::vector<std::string>{o.suite};
        for (const std::string& name : names) suites.push_back(sim::Suite::named(name));
        model = vla::policy_open(o.policy, o.unnorm_key, o.center_crop);
        for (const sim::Suite& suite : suites) model->check_suite(suite);
        const steer::SteerSet set = steer::steer_set_read(o.sets[0], *model);
        job.set.path = o.sets[0];
        job.set.neurons = set.neurons;
    });
    job.model = &*model;
    for (const sim::Suite& suite : suites) job.suites.push_back(&suite);
    job.seeds = seeds;
    job.threads = o.threads;
    job.out_dir = o.out;
    job.quiet = o.quiet;
    std::vector<steer::PaperMethod> methods = steer::paper_methods(o.pid);
    for (steer::PaperMethod& m : steer::paper_rl_methods(job, o.rl, !o.rl_per_suite, o.ablation)) methods.push_back(std::move(m));
    const steer::PaperTable table = steer::run_paper_table(job, methods);
    if (!dist::is_root()) return;
    print_paper_table(table.files, "height");
    print_paper_table(table.files, "speed");
    std::printf("\n");
    for (const steer::EvalFile& file : table.files) std::printf("wrote %s\n", file.path.c_str());
}

void run(const Options& o) {
    if (o.paper_table) return run_paper_table(o);
    // Every rank reads the policy, the sets and any RL file at the same paths; a failure on any is said once.
    std::vector<uint64_t> seeds;
    std::vector<sim::Suite> suites;
    std::unique_ptr<vla::PolicyModel> model;
    Steering s;
    dist::collective([&] {
        std::vector<ControllerSpec> specs;
        for (const std::string& c : o.controllers.empty() ? std::vector<std::string>{"pid"} : o.controllers)
            specs.push_back(parse_controller(c));
        check_usage(o, specs);
        seeds = parse_seeds(o.seeds);
        const std::vector<std::string> suite_names = o.suite == "all" ? sim::Suite::names() : std::vector<std::string>{o.suite};
        if (suite_names.size() > 1 && !o.task.empty() && o.suite_file.empty())
            usage_fail("--task", "names a task of one suite: give --suite too");
        if (!o.suite_file.empty()) suites.push_back(sim::Suite::load(o.suite_file));
        else
            for (const std::string& name : suite_names) suites.push_back(sim::Suite::named(name));
        model = vla::policy_open(o.policy, o.unnorm_key, o.center_crop);
        std::vector<const sim::Suite*> checked;
        for (const sim::Suite& suite : suites) model->check_suite(suite), checked.push_back(&suite);
        s = steering(o, *model, specs, seeds, checked);
        for (const sim::Suite& suite : suites) steer::selected_tasks(o.task, suite);  // a --task no suite has fails here, agreed
    });

    // The episodes are shared out over the ranks; rank 0 gathers them, prints and writes.
    std::vector<steer::MethodRun> runs;
    for (const sim::Suite& suite : suites) {
        const std::vector<int> tasks = steer::selected_tasks(o.task, suite);
        Progress progress(cat("eval ", suite.name, " ", s.method), tasks.size() * seeds.size(), "episodes", 1.0,
                          o.quiet || !dist::is_root());
        steer::MethodRun& r = runs.emplace_back();
        r.method = s.method;
        r.suite = &suite;
        r.episodes = steer::evaluate_steering(*model, suite, tasks, seeds, s.channels, o.threads, [&] { progress.advance(); });
        progress.finish();
    }
    if (!dist::is_root()) return;
    if (!o.out.empty()) steer::eval_write(o.out, steer::eval_json(s.info, runs));
    print_table(runs);
    if (!o.out.empty()) std::printf("wrote %s\n", o.out.c_str());
}

}  // namespace

void add_eval_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("eval", "Evaluate neuron sets by steering the embedded policy in the MuJoCo suites "
                                           "(open loop, PID or RL; CTRL-STEER's metrics)");
    static Options o;
    cmd->add_flag("--center-crop", o.center_crop, "With an OpenVLA --policy: LIBERO's evaluation crop (area 0.9, resized back), for models trained with image augmentation");
    cmd->add_option("--unnorm-key", o.unnorm_key, "With an OpenVLA --policy: the norm_stats dataset that un-normalises its actions (default: the only one)");
    cmd->add_option("--policy", o.policy, "Policy folder (models/minivla, one interp train-policy wrote, or an OpenVLA checkpoint)")->required();
    cmd->add_option("--set", o.sets, "Neuron set to steer (interp.neuron_set/1); repeat with --concept for several concepts");
    cmd->add_option("--concept", o.concepts, "What its set steers: height (c* = 2·h0) or speed (c* = 30 cm/s); one per --set");
    cmd->add_option("--controller", o.controllers, "none, static:C (alpha = C), pid, or rl:PATH (interp train-rl); one, or one per --set [pid]");
    auto* suite = cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal, long, or all")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)")->excludes(suite);
    cmd->add_option("--task", o.task, "One task, by name or 0-based index (default: every task)");
    cmd->add_option("--seeds", o.seeds, "Episodes from the seeds A-B (inclusive), below 1000")->capture_default_str();
    cmd->add_option("--threads", o.threads, "Episodes run side by side (the results do not depend on it)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    cmd->add_option("--kp", o.pid.kp, "PID proportional gain")->capture_default_str();
    cmd->add_option("--ki", o.pid.ki, "PID integral gain")->capture_default_str();
    cmd->add_option("--kd", o.pid.kd, "PID derivative gain")->capture_default_str();
    cmd->add_option("--window", o.pid.window, "Steps the PID integral sums over")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--alpha-max", o.pid.hi, "The PID's alpha ceiling (its floor is 0)")->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("-o,--out", o.out, "Write the results, with every episode's traces, to this file (interp.eval/1)");
    cmd->add_flag("--timings", o.timings, "Also write each episode's time split (policy, controller, simulation) into the file; "
                                          "the file then differs from run to run");
    cmd->add_flag("--paper-table", o.paper_table, "Run every method of CTRL-STEER's Tables 2 and 3 (unsteered, static 5/10/20, "
                                                  "PID, RL) for height and speed on --suite (or all) with --set; --out DIR gets "
                                                  "the eval files, resumable");
    cmd->add_option("--lambda", o.rl.lambda, "--paper-table's RL reward weight of task success")->capture_default_str();
    cmd->add_option("--rl-iterations", o.rl.iterations, "--paper-table's PPO iterations per controller")->capture_default_str();
    cmd->add_option("--rl-episodes", o.rl.episodes_per_iteration, "--paper-table's episodes per PPO iteration")->capture_default_str();
    cmd->add_option("--rl-warm-episodes", o.rl.imitation_episodes, "--paper-table's PID episodes each RL warm start imitates")
        ->capture_default_str();
    cmd->add_flag("--rl-per-suite", o.rl_per_suite, "--paper-table trains one task-agnostic RL controller per suite, not one per task");
    cmd->add_flag("--ablation", o.ablation, "--paper-table adds RL trained without the PID warm start");
    cmd->add_flag("-q,--quiet", o.quiet, "No progress bar");
    cmd->footer(
        "\nExamples:\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller pid --suite goal --out pid.json\n"
        "  interp eval --policy models/minivla --set set.json --concept speed --controller static:20 --suite all\n"
        "  interp eval --policy models/minivla --set up.json --concept height --set fast.json --concept speed --controller pid\n"
        "  interp eval --paper-table --policy models/minivla --set set.json --suite all --out paper/\n"
        "  mpirun -n 8 interp eval --paper-table --policy models/minivla --set set.json --suite all --threads 2 --out paper/\n"
        "\nUnder mpirun or srun the episodes (and the paper table's RL controllers) are shared out over the ranks; each\n"
        "reads the policy, sets and RL files at the same paths, and rank 0 writes the same bytes one process writes.\n");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
