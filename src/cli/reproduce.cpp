// interp reproduce: runs again what a file records and says whether it comes out the same — an
// evaluation's episodes (steer/reproduce.h), a projection cache's layers, a match's candidates,
// a filter's set (interp/reproduce.h) — and which of the ways the file was made (its provenance)
// differ from this run's. Exit 0 when everything matched, 1 otherwise. Parsing and printing only.
#include <cstdio>
#include <filesystem>

#include "interp/projection-cache.h"
#include "interp/reproduce.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/core/provenance.h"
#include "src/dist/cluster.h"
#include "src/steer/reproduce.h"

namespace interp::cli {

namespace {

struct Options {
    std::string file, policy, model, layers;
    size_t episodes = 0;
    int threads = 0;  // 0: every core
    bool quiet = false;
};

// How the file was made beside how this run is, and the fields that differ (date and command
// line aside).
void print_provenance(const Provenance& made) {
    std::printf("made by:  %s\n", provenance_summary(made).c_str());
    std::printf("this run: %s\n", provenance_summary(this_run()).c_str());
    if (provenance_empty(made)) return;
    const std::vector<ProvenanceDifference> diff = provenance_differences(made, this_run());
    if (diff.empty()) {
        std::printf("provenance: the same build, libraries, kernels, CPU, threads, cores and ranks\n");
        return;
    }
    std::printf("provenance that differs:\n");
    std::vector<std::vector<std::string>> table = {{"field", "in the file", "now"}};
    for (const ProvenanceDifference& d : diff) table.push_back({d.field, d.first.empty() ? "-" : d.first, d.second.empty() ? "-" : d.second});
    print_aligned(table, 2);
}

// Exit 1 once the outcome is printed: a result that differs is not an error message.
void finish(bool identical) {
    if (!identical) throw dist::Reported(1);
}

void reproduce_eval_file(const Options& o) {
    const steer::EvalFile file = steer::eval_read(o.file);
    const steer::EvalInfo info = steer::eval_info(file);  // a file that cannot be run again is refused before the progress bar shows
    steer::ReproduceParams p;
    p.episodes = o.episodes;
    p.policy = o.policy;
    p.threads = o.threads;
    const size_t count = steer::spread_sample(file.episodes.size(), o.episodes).size();
    Progress progress("reproduce", count, "episodes", 1.0, o.quiet);
    p.on_episode = [&] { progress.advance(); };
    const steer::EvalReproduction r = steer::reproduce_eval(file, info, p);
    progress.finish();
    print_provenance(provenance_of(file.document));  // after the run, which notes the kernels it chose
    for (const std::string& line : r.inputs_changed) std::printf("changed since: %s\n", line.c_str());
    std::printf("\n");
    std::vector<std::vector<std::string>> table = {{"episode", "suite", "task", "seed", "method", "set", "result"}};
    size_t same = 0;
    for (const steer::EpisodeCheck& e : r.episodes) {
        same += e.difference.empty();
        table.push_back({cat(e.index), e.suite, e.task_name, cat(e.seed), e.method, e.control < 0 ? "set" : cat("control ", e.control),
                         e.difference.empty() ? "identical" : "differs at " + e.difference});
    }
    print_aligned(table);
    std::printf("\n%zu of %zu episodes identical (of the file's %zu), with %s\n", same, r.episodes.size(), file.episodes.size(),
                r.policy_folder.c_str());
    std::printf("%s\n", r.summary_difference.empty() ? "the file's summaries follow from its episodes"
                                                     : cat("the file's summaries do not follow from its episodes: ", r.summary_difference).c_str());
    finish(r.identical());
}

// A cache's layers, candidates or a set, run again: how it was made beside this run, then each
// item identical or where it differs.
void print_checks(const Provenance& made, const Reproduction& r) {
    print_provenance(made);
    for (const std::string& line : r.inputs_changed) std::printf("changed since: %s\n", line.c_str());
    std::printf("\n");
    std::vector<std::vector<std::string>> table = {{"item", "result"}};
    for (const ItemCheck& i : r.items) table.push_back({i.item, i.difference.empty() ? "identical" : "differs at " + i.difference});
    print_aligned(table);
    finish(r.identical());
}

void reproduce_cache_file(const Options& o) {
    const ProjectionCache cache(o.file);
    const auto it = cache.metadata().find("provenance");
    const Provenance made = it == cache.metadata().end() ? Provenance{} : provenance_from_json(json_parse(it->second, o.file));
    CacheReproduceParams p;
    p.model = o.model;
    p.threads = o.threads;
    if (!o.layers.empty()) {
        const IndexRange range = parse_range("--layers", o.layers);
        p.layer_begin = range.begin;
        p.layer_end = range.end;
    }
    const Reproduction r = reproduce_cache(o.file, p);
    print_checks(made, r);
}

// An option for another kind of file than the one given is a mistake worth saying, not ignoring.
void check_usage(const Options& o, bool eval, bool cache) {
    if (!eval && !o.policy.empty()) usage_fail("--policy", "applies to evaluation files");
    if (!eval && o.episodes > 0) usage_fail("--episodes", "applies to evaluation files");
    if (!cache && !o.model.empty()) usage_fail("--model", "applies to projection caches");
    if (!cache && !o.layers.empty()) usage_fail("--layers", "applies to projection caches");
}

void run(const Options& o) {
    if (std::filesystem::is_directory(o.file))
        fail(o.file, ": a folder; give one result file (a paper table's are its height-SUITE.json and speed-SUITE.json)");
    if (!std::filesystem::is_regular_file(o.file)) fail(o.file, ": no such file");
    if (std::filesystem::path(o.file).extension() == ".safetensors") {
        check_usage(o, false, true);
        return reproduce_cache_file(o);
    }
    const nlohmann::json doc = json_read_file(o.file);
    const std::string schema = doc.is_object() && doc.contains("schema") && doc["schema"].is_string() ? doc["schema"].get<std::string>() : "";
    check_usage(o, schema == "interp.eval/1", false);
    if (schema == "interp.eval/1") return reproduce_eval_file(o);
    if (schema == "interp.candidates/1" || schema == "interp.neuron_set/1") {
        const Reproduction r = schema == "interp.candidates/1" ? reproduce_candidates(o.file, o.threads) : reproduce_set(o.file);
        return print_checks(provenance_of(doc), r);
    }
    fail(o.file, ": interp reproduce runs again evaluation results, projection caches, candidates and neuron sets, not '",
         schema.empty() ? "(no schema)" : schema, "'");
}

}  // namespace

void add_reproduce_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("reproduce", "Run again what a result file records and say whether it comes out the same, "
                                                "and how this run differs from the one that made it");
    static Options o;
    cmd->add_option("file", o.file, "An evaluation file (interp eval), projection cache (project), candidates (match) or "
                                    "neuron set (filter)")->required();
    cmd->add_option("--episodes", o.episodes, "An evaluation file: run this many of its episodes, spread evenly over it (0: all)")
        ->capture_default_str()
        ->check(non_negative());
    cmd->add_option("--policy", o.policy, "An evaluation file: run with this policy folder instead of the one it records");
    cmd->add_option("--model", o.model, "A projection cache: project with this checkpoint instead of the one it records");
    cmd->add_option("--layers", o.layers, "A projection cache: the layers to project again, A-B (default: its first layer)");
    add_threads_option(cmd, o.threads, "Threads: episodes side by side, or the projection's and the match's");
    cmd->add_flag("-q,--quiet", o.quiet, "No progress bar");
    cmd->footer("\nExamples:\n"
                "  interp reproduce demo/eval-pid.json\n"
                "  interp reproduce paper/height-goal.json --episodes 20\n"
                "  interp reproduce demo/projection.safetensors --layers 0-3\n"
                "  interp reproduce demo/motion-set.json\n"
                "\nEach episode is run with the seed, task, neuron set (or control set), controller and policy the file\n"
                "records, and its metrics and per-step traces are compared value for value with the file's; where they\n"
                "differ, the first field and step that differ are named. A cache's layers are projected again and compared\n"
                "bit for bit; candidates are matched again, a set filtered again from its candidates and decisions.\n"
                "Exit status 0: everything identical; 1: not.\n");
    cmd->callback([] {
        o.threads = thread_count(o.threads);
        run(o);
    });
}

}  // namespace interp::cli
