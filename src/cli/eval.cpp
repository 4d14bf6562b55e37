// interp eval: headless evaluation of neuron sets by closed-loop steering (src/steer): a policy
// (the embedded one or an OpenVLA checkpoint) acts in a suite while a controller (none, static, PID or a trained RL
// controller) sets the activations of a set's neurons at every step; prints the CTRL-STEER metrics
// per method and writes them, with every episode's traces, as interp.eval/1. --paper-table runs
// every method of the paper's Tables 2 and 3 for both concepts. Parsing and printing only.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/core/stats.h"
#include "src/dist/cluster.h"
#include "src/steer/controller-spec.h"
#include "src/steer/eval-file.h"
#include "src/steer/paper-table.h"
#include "src/steer/pid-tune.h"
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
    std::string policy, suite = "goal", suite_file, task, seeds = "0-19", out, sweep;
    vla::OpenVlaOptions openvla;
    std::vector<std::string> sets, concepts, controllers;
    int controls = 0;
    uint64_t controls_seed = 0;
    bool no_baseline = false, no_hook_effect = false;
    steer::PidParams pid;
    steer::RlTrainParams rl = paper_rl_defaults();
    bool rl_per_suite = false, ablation = false;
    int threads = 0;  // 0: every core
    bool timings = false, quiet = false, paper_table = false;
};

// A --controller value: none, static:C, pid, pid:PATH or rl:PATH (the file read later). A value
// that names no controller, as a misspelt concept, is bad usage (exit 2); a seed range the suite
// reserves for training, like a set that does not fit the model, is bad input (exit 1).
using steer::ControllerSpec;
using Kind = steer::ControllerSpec::Kind;

ControllerSpec parse_controller(const std::string& text, const steer::PidParams& pid) {
    ControllerSpec s;
    s.pid = pid;
    if (text == "none") return s;
    if (text == "static") return s.kind = Kind::fixed, s;  // C from --sweep
    if (text == "pid") return s.kind = Kind::pid, s;
    if (text.rfind("pid:", 0) == 0 && text.size() > 4) return s.kind = Kind::pid, s.pid_file = text.substr(4), s;
    if (text.rfind("static:", 0) == 0) {
        s.kind = Kind::fixed;
        try {
            size_t used = 0;
            s.alpha = std::stod(text.substr(7), &used);
            if (used == text.size() - 7 && std::isfinite(s.alpha)) return s;
        } catch (const std::exception&) {
        }
        usage_fail("--controller", "'", text, "': static:C needs a number C, e.g. static:10");
    }
    if (text.rfind("rl:", 0) == 0 && text.size() > 3) return s.kind = Kind::rl, s.rl = {{"", text.substr(3), ""}}, s;
    usage_fail("--controller", "'", text, "' is not a controller: none, static:C, pid, pid:PATH or rl:PATH");
}

// The method's name as the paper's tables print it (an RL controller's from its file).
std::string method_name(const ControllerSpec& s, const steer::RlPolicy* rl = nullptr) {
    switch (s.kind) {
        case Kind::none: return "unsteered";
        case Kind::fixed: return cat("C=", s.alpha);
        case Kind::pid: return s.pid_file.empty() ? "CTRL-STEER(PID)" : "PID (tuned)";
        case Kind::rl: return rl && !rl->meta.pid_init ? "RL (no PID init)" : "CTRL-STEER(RL)";
    }
    return "";
}

// An RL controller file for this channel: trained for its concept, set and policy, and for the
// suite and task evaluated (a per-task controller steers its own task only).
steer::RlPolicy rl_for(const std::string& path, steer::SteerConcept quantity, const steer::SteerSet& set, const vla::PolicyModel& model,
                       const std::vector<const sim::Suite*>& suites, const std::string& task) {
    steer::RlPolicy rl = steer::rl_load(path);
    steer::rl_check_fit(rl, quantity, set.neurons, model.checkpoint().fingerprint());
    for (const sim::Suite* suite : suites) {
        if (suite->name != rl.meta.suite)
            fail(path, ": trained on the ", rl.meta.suite, " suite, not ", suite->name, "; train one with interp train-rl --suite ",
                 suite->name);
        if (rl.meta.task != "all" && (task.empty() || suite->tasks[suite->task_index(task)].name != rl.meta.task))
            fail(path, ": trained on task ", rl.meta.task, " alone; evaluate it with --task ", rl.meta.task,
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

// --sweep alpha=A,B,...: the static controller's coefficients, in order.
std::vector<double> parse_sweep(const std::string& text) {
    if (text.rfind("alpha=", 0) != 0 || text.size() == 6)
        usage_fail("--sweep", "'", text, "': give the coefficients to sweep, e.g. alpha=0,2,5,10,15,20");
    std::vector<double> values;
    size_t at = 6;
    while (at <= text.size()) {
        const size_t comma = std::min(text.find(',', at), text.size());
        const std::string item = text.substr(at, comma - at);
        size_t used = 0;
        double v = 0;
        try {
            v = std::stod(item, &used);
        } catch (const std::exception&) {
        }
        if (item.empty() || used != item.size() || !std::isfinite(v)) usage_fail("--sweep", "'", item, "' is not a number");
        if (std::find(values.begin(), values.end(), v) != values.end()) usage_fail("--sweep", item, " is given twice");
        values.push_back(v);
        at = comma + 1;
    }
    return values;
}

void check_usage(const Options& o, const std::vector<ControllerSpec>& specs) {
    if (!std::filesystem::is_directory(o.policy)) usage_fail("--policy", "'", o.policy, "' is not a policy folder");
    if (o.sets.empty()) usage_fail("--set", "give the neuron set to steer (interp filter writes one)");
    if (o.concepts.size() != o.sets.size())
        usage_fail("--concept", "give one --concept per --set (", o.concepts.size(), " concepts for ", o.sets.size(), " sets)");
    for (const std::string& c : o.concepts)
        if (!steer::concept_from_name(c)) usage_fail("--concept", "'", c, "' is not a concept: height or speed");
    if (specs.size() != 1 && specs.size() != o.sets.size())
        usage_fail("--controller", "give one controller, or one per --set (", specs.size(), " for ", o.sets.size(), " sets)");
    if (o.sets.size() > 1)
        for (const ControllerSpec& s : specs)
            if (s.kind == Kind::none)
                usage_fail("--controller", "'none' steers nothing: it cannot be combined with other concepts");
    const bool bare_static = specs.size() == 1 && specs[0].kind == Kind::fixed && o.controllers[0] == "static";
    if (!o.sweep.empty() && !bare_static) usage_fail("--sweep", "sweeps the static controller's alpha: give --controller static");
    if (o.sweep.empty() && bare_static) usage_fail("--controller", "static needs its alpha (static:10), or --sweep alpha=A,B,...");
    if ((o.controls > 0 || !o.sweep.empty()) && o.sets.size() > 1)
        usage_fail(o.controls > 0 ? "--controls" : "--sweep", "works with one --set");
    if (o.controls > 0 && specs[0].kind == Kind::none)
        usage_fail("--controls", "compares steered sets: 'none' steers nothing");
    if (o.controls > 0 && o.no_baseline)
        usage_fail("--controls", "ranks the set's effect against unsteered among its controls': leave out --no-baseline");
}

// One arm of the evaluation: a method with the set or one of its controls, on the same episodes.
struct Arm {
    std::string method;
    int control = -1;
    steer::SteerPlan plan;
};

struct Steering {
    std::vector<Arm> arms;
    steer::EvalInfo info;
};

Steering steering(const Options& o, const vla::PolicyModel& model, const std::vector<ControllerSpec>& given,
                  const std::vector<uint64_t>& seeds, const std::vector<const sim::Suite*>& suites) {
    Steering s;
    s.info.policy_folder = std::filesystem::absolute(model.dir()).lexically_normal().string();
    s.info.policy_fingerprint = model.checkpoint().fingerprint();
    s.info.openvla = o.openvla;
    if (!o.suite_file.empty())
        s.info.suite_file = std::filesystem::absolute(o.suite_file).lexically_normal().string();
    s.info.seeds = seeds;
    s.info.timings = o.timings;
    s.info.hook_effect = !o.no_hook_effect;
    // One list of controllers (one per set) per swept value, or the given ones.
    std::vector<std::vector<ControllerSpec>> variants;
    if (o.sweep.empty()) variants.push_back(given.size() == 1 ? std::vector<ControllerSpec>(o.sets.size(), given[0]) : given);
    else
        for (double c : parse_sweep(o.sweep)) {
            ControllerSpec fixed;
            fixed.kind = Kind::fixed;
            fixed.alpha = c;
            variants.push_back({fixed});
        }
    std::vector<steer::SteerSet> sets;
    for (size_t i = 0; i < o.sets.size(); ++i) {
        sets.push_back(steer::steer_set_read(o.sets[i], model));
        s.info.sets.push_back({*steer::concept_from_name(o.concepts[i]), o.sets[i], sets.back().neurons});
    }
    if (o.controls > 0) {
        s.info.controls_seed = o.controls_seed;
        s.info.controls = steer::draw_control_sets(sets[0].neurons, model.checkpoint().config().d_ff, o.controls, o.controls_seed);
    }
    // Per set, the controller of `specs` (an RL or tuned PID file read once, and checked against
    // the set: its controls are steered by the same controller), recorded in the file as it ran.
    auto controllers_for = [&](std::vector<ControllerSpec> specs, const std::string& name) {
        steer::MethodSpec m;
        std::vector<steer::ControllerMaker> makers;
        for (size_t i = 0; i < sets.size(); ++i) {
            ControllerSpec& spec = specs[i];
            const steer::SteerConcept quantity = s.info.sets[i].quantity;
            std::vector<steer::RlPolicy> rl;
            if (spec.kind == Kind::rl) {
                rl.push_back(rl_for(spec.rl.at(0).path, quantity, sets[i], model, suites, o.task));
                spec = steer::rl_spec(rl);
            }
            if (spec.kind == Kind::pid && !spec.pid_file.empty()) {
                const steer::PidFile tuned = steer::pid_read(spec.pid_file);
                for (const sim::Suite* suite : suites)
                    steer::pid_check_fit(tuned, quantity, sets[i].neurons, model.checkpoint().fingerprint(), suite->name);
                spec.pid = tuned.gains;
                spec.pid_file = std::filesystem::absolute(spec.pid_file).lexically_normal().string();
            }
            makers.push_back(steer::controller_maker(spec, *suites.front(), rl));  // RL: one suite (rl_for)
            m.method += (i ? " + " : "") + method_name(spec, rl.empty() ? nullptr : &rl.front());
        }
        if (!name.empty()) m.method = name;
        m.controllers = std::move(specs);
        s.info.methods.push_back(m);
        return std::make_pair(m.method, makers);
    };
    const bool steers = given[0].kind != Kind::none;
    if (steers && !o.no_baseline) {
        // One name however many sets it leaves alone.
        const auto [method, makers] = controllers_for(std::vector<ControllerSpec>(sets.size(), ControllerSpec{}), steer::kBaselineMethod);
        s.arms.push_back({method, -1, steer::eval_plan(s.info, makers, -1)});
    }
    for (const std::vector<ControllerSpec>& specs : variants) {
        const auto [method, makers] = controllers_for(specs, "");
        for (int control = -1; control < o.controls; ++control) s.arms.push_back({method, control, steer::eval_plan(s.info, makers, control)});
    }
    return s;
}


const steer::Metric kTableMetrics[] = {steer::Metric::success,    steer::Metric::height_mean, steer::Metric::height_p95,
                                       steer::Metric::aat,        steer::Metric::speed_mean,  steer::Metric::sat};

std::string cell(const steer::MetricsSummary& m, steer::Metric metric, bool sign) {
    return metric == steer::Metric::success ? steer::format_interval(m[metric].scaled(100), 1, sign)
                                            : steer::format_interval(m[metric], steer::metric_info(metric).digits, sign);
}

std::vector<std::string> metric_header(const char* first, const char* second) {
    return {first, second, "n", "SR (%)", "height (m)", "p95 (m)", "AAT (m·s)", "speed (cm/s)", "SAT (cm/s)"};
}

// Every summary over all tasks, then the paired differences, the direction and the controls.
void print_summaries(const steer::EvalInfo& info, const std::vector<steer::MethodRun>& runs) {
    const std::vector<steer::SummaryRow> rows = steer::summarize_episodes(steer::episode_records(runs), false);
    std::printf("Mean [95%% bootstrap interval] over the episodes:\n");
    std::vector<std::vector<std::string>> table = {metric_header("suite", "method")};
    for (const steer::SummaryRow& r : rows) {
        if (r.control >= 0) continue;
        std::vector<std::string> line = {r.suite, r.method, cat(r.metrics.episodes)};
        for (steer::Metric m : kTableMetrics) line.push_back(cell(r.metrics, m, false));
        table.push_back(std::move(line));
    }
    print_aligned(table, 2);
    int64_t fewest = std::numeric_limits<int64_t>::max();
    for (const steer::SummaryRow& r : rows)
        if (r.control < 0) fewest = std::min<int64_t>(fewest, r.metrics.episodes);
    if (fewest < 10)
        std::printf("(%lld episode%s in the smallest row: bootstrap intervals over fewer than 10 are rough, and over 1 a point; "
                    "give more --seeds before reading a difference or a direction into them)\n",
                    static_cast<long long>(fewest), fewest == 1 ? "" : "s");
    const bool paired = std::any_of(rows.begin(), rows.end(), [](const steer::SummaryRow& r) { return r.pairs > 0; });
    if (paired) {
        std::printf("\nDifference from unsteered on the same (task, seed) episodes, mean [95%% interval]:\n");
        table = {metric_header("suite", "method")};
        table[0][2] = "pairs";
        for (const steer::SummaryRow& r : rows) {
            if (r.control >= 0 || r.pairs == 0) continue;
            std::vector<std::string> line = {r.suite, r.method, cat(r.pairs)};
            for (steer::Metric m : kTableMetrics) line.push_back(cell(r.paired, m, true));
            table.push_back(std::move(line));
        }
        print_aligned(table, 2);
    }
    table = {{"suite", "method", "x", "y", "z", "direction"}};
    for (const steer::SummaryRow& r : rows) {
        if (r.control >= 0 || r.method == steer::kBaselineMethod || (!info.hook_effect && r.pairs == 0)) continue;
        const steer::MetricsSummary& m = info.hook_effect ? r.metrics : r.paired;
        const steer::Metric first = info.hook_effect ? steer::Metric::hook_x : steer::Metric::move_x;
        std::vector<std::string> line = {r.suite, r.method};
        for (int a = 0; a < 3; ++a) line.push_back(steer::format_interval(m[steer::axis_metric(first, a)], 2, true));
        const std::string d = steer::steering_direction(r);
        line.push_back(d == "0" ? "none (every interval holds 0)" : d);
        table.push_back(std::move(line));
    }
    if (table.size() > 1) {
        std::printf("\n%s (mm/step), mean [95%% interval]:\n",
                    info.hook_effect ? "The hook's effect on the command, per axis" : "The tool's move against unsteered, per axis");
        print_aligned(table, 2);
    }
    const std::vector<steer::NullComparison> null = steer::compare_to_controls(rows);
    if (null.empty()) return;
    std::printf("\nThe set against %zu random sets of its size and layers (controls seed %llu): its effect, the controls' "
                "median [min, max],\nits rank among all (1 = the largest; a range where controls tie with it) and the one-sided p-values (1 + controls at "
                "least / at most as large) / (N + 1):\n",
                info.controls.size(), static_cast<unsigned long long>(info.controls_seed));
    table = {{"suite", "method", "metric", "set", "controls", "rank", "p upper", "p lower"}};
    for (const steer::NullComparison& c : null) {
        const auto& metric = steer::metric_info(c.metric);
        const bool shown = std::find(std::begin(kTableMetrics), std::end(kTableMetrics), c.metric) != std::end(kTableMetrics) ||
                           (info.hook_effect ? c.metric >= steer::Metric::hook_x : c.metric >= steer::Metric::move_x && c.metric <= steer::Metric::move_z);
        if (!shown) continue;
        const double scale = c.metric == steer::Metric::success ? 100.0 : 1.0;
        const int digits = c.metric == steer::Metric::success ? 1 : metric.digits;
        std::vector<double> sorted = c.null_effects;
        std::sort(sorted.begin(), sorted.end());
        char set[32], controls[96], p[2][16];
        std::snprintf(set, sizeof set, "%+.*f", digits, scale * c.set_effect);
        std::snprintf(controls, sizeof controls, "%+.*f [%+.*f, %+.*f]", digits, scale * percentile_linear(sorted, 50), digits,
                      scale * sorted.front(), digits, scale * sorted.back());
        std::snprintf(p[0], sizeof p[0], "%.3f", c.p_upper);
        std::snprintf(p[1], sizeof p[1], "%.3f", c.p_lower);
        // Controls whose effect equals the set's share its rank: "1-4/4", not a first place.
        const auto tied = std::count(c.null_effects.begin(), c.null_effects.end(), c.set_effect);
        const std::string rank = tied > 0 ? cat(c.rank, "-", c.rank + tied) : cat(c.rank);
        table.push_back({c.suite, c.method, cat(metric.key, *metric.unit ? cat(" (", metric.unit, ")") : std::string(c.metric == steer::Metric::success ? " (%)" : "")),
                         set, controls, cat(rank, "/", c.null_effects.size() + 1), p[0], p[1]});
    }
    print_aligned(table, 2);
}

void print_times(const std::vector<steer::MethodRun>& runs) {
    std::vector<steer::SteeredEpisode> all;
    for (const steer::MethodRun& run : runs) all.insert(all.end(), run.episodes.begin(), run.episodes.end());
    const steer::TimeSplit t = steer::time_split(all);
    std::printf("\nTime per step: policy %.3f ms + controller %.4f ms + simulation %.3f ms, over %lld steps\n", t.policy_ms,
                t.controller_ms, t.sim_ms, static_cast<long long>(t.steps));
}

// A table of the paper's layout from the episodes of the eval files of one concept: mean ± std
// [95% interval] per method, as the paper gives mean ± std.
void print_paper_table(const std::vector<steer::EvalFile>& files, const std::string& quantity) {
    const bool height = quantity == "height";
    std::printf("\n%s steering (%s), mean ± std [95%% bootstrap interval]\n", height ? "Height" : "Speed",
                height ? "CTRL-STEER Table 2" : "CTRL-STEER Table 3");
    using steer::Metric;
    const std::vector<Metric> metrics = height ? std::vector<Metric>{Metric::height_mean, Metric::height_p95, Metric::aat, Metric::success}
                                               : std::vector<Metric>{Metric::speed_mean, Metric::sat, Metric::success};
    std::vector<std::vector<std::string>> table = {height ? std::vector<std::string>{"suite", "method", "Height (m)", "95th percentile", "AAT (m·s)", "SR (%)"}
                                                          : std::vector<std::string>{"suite", "method", "Speed (cm/s)", "SAT (cm/s)", "SR (%)"}};
    for (const steer::EvalFile& file : files) {
        if (file.concept_name != quantity) continue;
        for (const steer::SummaryRow& row : steer::summarize_episodes(steer::episode_records(file), false)) {
            std::vector<std::string> line = {row.suite, row.method};
            for (Metric m : metrics) {
                const int digits = m == Metric::success ? 1 : height ? 3 : 2;
                steer::Estimate e = row.metrics[m];
                if (m == Metric::success) e = e.scaled(100);
                char interval[64];
                std::snprintf(interval, sizeof interval, " [%.*f, %.*f]", digits, e.ci.lo, digits, e.ci.hi);
                line.push_back(steer::format_mean_std(e, digits) + interval);
            }
            table.push_back(std::move(line));
        }
    }
    print_aligned(table);
}

// The most episodes an arm runs in one suite: what an OpenVLA policy's cores are shared by.
int64_t episodes_per_arm(const std::vector<sim::Suite>& suites, const std::string& task, const std::vector<uint64_t>& seeds) {
    size_t most = 0;
    for (const sim::Suite& suite : suites) most = std::max(most, steer::selected_tasks(task, suite).size() * seeds.size());
    return static_cast<int64_t>(most);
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
        // The RL rows train on batches of episodes each rank runs itself, --threads at a time.
        model = vla::policy_open(o.policy, o.openvla, threads_each(o.threads));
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
    // --out is a folder with --paper-table, a file without: now that it is known which, check it.
    if (!o.out.empty())
        if (const std::string problem = output_problem_agreed(o.out, o.paper_table ? Output::folder : Output::file); !problem.empty())
            usage_fail("--out", problem);
    if (o.paper_table) return run_paper_table(o);
    // Every rank reads the policy, the sets and any RL file at the same paths; a failure on any is said once.
    std::vector<uint64_t> seeds;
    std::vector<sim::Suite> suites;
    std::unique_ptr<vla::PolicyModel> model;
    Steering s;
    dist::collective([&] {
        std::vector<ControllerSpec> specs;
        for (const std::string& c : o.controllers.empty() ? std::vector<std::string>{"pid"} : o.controllers)
            specs.push_back(parse_controller(c, o.pid));
        check_usage(o, specs);
        seeds = parse_seeds(o.seeds);
        const std::vector<std::string> suite_names = o.suite == "all" ? sim::Suite::names() : std::vector<std::string>{o.suite};
        if (suite_names.size() > 1 && !o.task.empty() && o.suite_file.empty())
            usage_fail("--task", "names a task of one suite, and --suite all runs four: give --suite spatial, object, goal or long");
        if (!o.suite_file.empty()) suites.push_back(sim::Suite::load(o.suite_file));
        else
            for (const std::string& name : suite_names) suites.push_back(sim::Suite::named(name));
        const int64_t episodes = episodes_per_arm(suites, o.task, seeds);  // a --task no suite has fails here, agreed
        model = vla::policy_open(o.policy, o.openvla, dist::cores_per_unit(episodes, o.threads));
        std::vector<const sim::Suite*> checked;
        for (const sim::Suite& suite : suites) model->check_suite(suite), checked.push_back(&suite);
        s = steering(o, *model, specs, seeds, checked);
    });

    // The episodes are shared out over the ranks; rank 0 gathers them, prints and writes. Every
    // arm runs the same (task, seed) episodes.
    std::vector<steer::MethodRun> runs;
    for (const sim::Suite& suite : suites) {
        const std::vector<int> tasks = steer::selected_tasks(o.task, suite);
        // One arm: its method; several (a baseline, a sweep, controls): how many.
        const uint64_t per_arm = tasks.size() * seeds.size();
        UnitProgress progress(cat("eval ", suite.name, " ", s.arms.size() == 1 ? s.arms[0].method : cat(s.arms.size(), " arms")),
                              s.arms.size() * per_arm, static_cast<uint64_t>(suite.max_steps), "episodes", o.quiet || !dist::is_root());
        for (size_t a = 0; a < s.arms.size(); ++a) {
            const Arm& arm = s.arms[a];
            steer::MethodRun& r = runs.emplace_back();
            r.method = arm.method;
            r.control = arm.control;
            r.suite = &suite;
            r.episodes = steer::evaluate_steering(*model, suite, tasks, seeds, arm.plan, o.threads, &progress, a * per_arm);
        }
        progress.finish();
    }
    if (!dist::is_root()) return;
    if (!o.out.empty()) steer::eval_write(o.out, steer::eval_json(s.info, runs));
    print_summaries(s.info, runs);
    print_times(runs);
    if (!o.out.empty()) std::printf("wrote %s\n", o.out.c_str());
}

}  // namespace

void add_eval_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("eval", "Evaluate neuron sets by steering a policy (models/minivla or OpenVLA) in the MuJoCo suites "
                                           "(open loop, PID or RL; CTRL-STEER's metrics)");
    static Options o;
    add_openvla_options(cmd, o.openvla, "With an OpenVLA --policy");
    cmd->add_option("--policy", o.policy, "Policy folder (models/minivla, one interp train-policy wrote, or an OpenVLA checkpoint)")->required();
    cmd->add_option("--set", o.sets, "Neuron set to steer (interp.neuron_set/1); repeat with --concept for several concepts");
    cmd->add_option("--concept", o.concepts, "What its set steers: height (c* = 2·h0) or speed (c* = 30 cm/s); one per --set");
    cmd->add_option("--controller", o.controllers, "none, static:C (alpha = C), static (with --sweep), pid (the paper's "
                                                   "gains), pid:PATH (interp tune-pid), or rl:PATH (interp train-rl); one, "
                                                   "or one per --set [pid]");
    auto* suite = cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal, long, or all")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)")->excludes(suite);
    cmd->add_option("--task", o.task, "One task, by name or 0-based index (default: every task)");
    cmd->add_option("--seeds", o.seeds, "Episodes from the seeds A-B (inclusive), below 1000")->capture_default_str();
    add_threads_option(cmd, o.threads, "Episodes run side by side");
    cmd->add_option("--kp", o.pid.kp, "PID proportional gain")->capture_default_str();
    cmd->add_option("--ki", o.pid.ki, "PID integral gain")->capture_default_str();
    cmd->add_option("--kd", o.pid.kd, "PID derivative gain")->capture_default_str();
    cmd->add_option("--window", o.pid.window, "Steps the PID integral sums over")->capture_default_str()->check(positive());
    cmd->add_option("--alpha-max", o.pid.hi, "The PID's alpha ceiling (its floor is 0)")->capture_default_str()->check(non_negative());
    auto* no_baseline = cmd->add_flag("--no-baseline", o.no_baseline, "Leave out the unsteered run on the same episodes that every summary is "
                                                  "paired against");
    auto* controls = cmd->add_option("--controls", o.controls, "Also steer N random sets of the set's size and layers (none of its neurons) "
                                              "with the same controller and episodes, and rank the set's effect among theirs")
        ->capture_default_str()
        ->check(non_negative());
    auto* controls_seed = cmd->add_option("--controls-seed", o.controls_seed, "Seed the random control sets are drawn from (recorded in the file)")
        ->capture_default_str();
    auto* sweep = cmd->add_option("--sweep", o.sweep, "With --controller static: one run per alpha, e.g. alpha=0,2,5,10,15,20 (dose-response)");
    auto* no_hook_effect = cmd->add_flag("--no-hook-effect", o.no_hook_effect, "Do not measure the hook's effect on the command (one more forward pass "
                                                        "per steered step, no simulation)");
    cmd->add_option("-o,--out", o.out, "Write the results, with every episode's traces, to this file (interp.eval/1)")
        ->check(output_path(Output::either));
    auto* timings = cmd->add_flag("--timings", o.timings, "Also write each episode's time split (policy, controller, simulation) into the file; "
                                          "the file then differs from run to run");
    auto* paper = cmd->add_flag("--paper-table", o.paper_table, "Run every method of CTRL-STEER's Tables 2 and 3 (unsteered, static 5/10/20, "
                                                  "PID, RL) for height and speed on --suite (or all) with --set; --out DIR gets "
                                                  "the eval files, resumable");
    // The paper table runs its own methods, with their baseline and hook effect, and no controls.
    for (CLI::Option* alone : {no_baseline, controls, controls_seed, sweep, no_hook_effect, timings}) alone->excludes(paper);
    cmd->add_option("--lambda", o.rl.lambda, "--paper-table's RL reward weight of task success")->capture_default_str()->needs(paper);
    cmd->add_option("--rl-iterations", o.rl.iterations, "--paper-table's PPO iterations per controller")
        ->capture_default_str()
        ->check(positive())
        ->needs(paper);
    cmd->add_option("--rl-episodes", o.rl.episodes_per_iteration, "--paper-table's episodes per PPO iteration")
        ->capture_default_str()
        ->check(positive())
        ->needs(paper);
    cmd->add_option("--rl-warm-episodes", o.rl.imitation_episodes, "--paper-table's PID episodes each RL warm start imitates")
        ->capture_default_str()
        ->check(positive())
        ->needs(paper);
    cmd->add_flag("--rl-per-suite", o.rl_per_suite, "--paper-table trains one task-agnostic RL controller per suite, not one per task")->needs(paper);
    cmd->add_flag("--ablation", o.ablation, "--paper-table adds RL trained without the PID warm start")->needs(paper);
    cmd->add_flag("-q,--quiet", o.quiet, "No progress bar");
    cmd->footer(
        "\nExamples:\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller pid --suite goal --out pid.json\n"
        "  interp eval --policy models/minivla --set set.json --concept speed --controller static:20 --suite all\n"
        "  interp eval --policy models/minivla --set up.json --concept height --set fast.json --concept speed --controller pid\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller static:20 --controls 10 --out c.json\n"
        "  interp eval --policy models/minivla --set set.json --concept height --controller static --sweep alpha=0,5,10,20\n"
        "  interp eval --paper-table --policy models/minivla --set set.json --suite all --out paper/\n"
        "  mpirun -n 8 interp eval --paper-table --policy models/minivla --set set.json --suite all --threads 2 --out paper/\n"
        "\nEvery steered evaluation also runs the policy unsteered on the same (task, seed) episodes (leave it out with\n"
        "--no-baseline): each summary carries a 95% bootstrap interval and its paired difference from unsteered.\n"
        "\nUnder mpirun or srun the episodes (and the paper table's RL controllers) are shared out over the ranks; each\n"
        "reads the policy, sets and RL files at the same paths, and rank 0 writes the same bytes one process writes.\n");
    cmd->callback([] {
        o.threads = thread_count(o.threads);
        run(o);
    });
}

}  // namespace interp::cli
