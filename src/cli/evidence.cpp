// interp evidence: every listed neuron's activation at every step of a policy's episodes (the
// embedded policy's or an OpenVLA checkpoint's), beside what the policy said and did, with each neuron's distribution, top steps and
// correlations (src/steer/evidence.h); or, for a text model, at every token of a text file's
// lines, with its top contexts (interp/text-evidence.h); written as interp.evidence/1. Parsing
// and printing only.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "interp/match.h"
#include "interp/neuron-hook.h"
#include "interp/neuron-set.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"
#include "src/steer/evidence.h"
#include "src/steer/selection.h"
#include "interp/text-evidence.h"
#include "src/vla/policy.h"

namespace interp::cli {

namespace {

struct Options {
    std::string policy, set, candidates, suite = "goal", suite_file, task, seeds = "0-9", out, model, text_file;
    steer::EvidenceParams params;
    vla::OpenVlaOptions openvla;
    bool quiet = false;
};

// The neurons of a set (its `neurons`) or of candidates (every one), checked against the
// model, with the concept word each was matched to.
template <typename Params>
void read_neurons(const Options& o, const model::Checkpoint& ck, Params& p) {
    const std::vector<Neuron>* listed = nullptr;
    NeuronSet set;
    Candidates candidates;
    if (!o.set.empty()) {
        set = neuron_set_read(o.set);
        p.neurons = neuron_set_ids(set, o.set, ck);
        listed = &set.neurons;
        p.source = o.set;
    } else {
        candidates = candidates_read(o.candidates);
        neurons_check_fit(candidates.model, candidates.neurons, o.candidates, model_info(ck));
        for (const Neuron& n : candidates.neurons) p.neurons.push_back({n.layer, n.index});
        listed = &candidates.neurons;
        p.source = o.candidates;
    }
    for (const Neuron& n : *listed) p.words.push_back(n.matched_token);
}

// A text model's evidence: every token of every non-empty line of --text-file.
void run_text(const Options& o) {
    const model::Checkpoint ck(o.model);
    const model::Engine engine(ck, o.params.threads);
    TextEvidenceParams p;
    p.top_contexts = o.params.top_steps;
    p.bins = o.params.bins;
    p.text_file = o.text_file;
    read_neurons(o, ck, p);
    std::vector<std::string> lines;
    std::string line;
    std::istringstream in(read_text_file(o.text_file));
    while (std::getline(in, line)) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (!line.empty()) lines.push_back(line);
    }
    const nlohmann::ordered_json e = text_evidence_json(engine, lines, p);
    json_write_file(o.out, e, -1);
    std::printf("%zu lines; each neuron's activation at every token, and where it is highest:\n", lines.size());
    std::vector<std::vector<std::string>> table = {{"neuron", "word", "mean", "std", "max", "its top context"}};
    for (const auto& n : e["neurons"]) {
        char stats[3][24];
        std::snprintf(stats[0], sizeof stats[0], "%+.3f", n["mean"].get<double>());
        std::snprintf(stats[1], sizeof stats[1], "%.3f", n["std"].get<double>());
        std::snprintf(stats[2], sizeof stats[2], "%+.3f", n["max"].get<double>());
        table.push_back({cat("L", n["layer"].get<int64_t>(), ":", n["index"].get<int64_t>()), n["word"].get<std::string>(), stats[0], stats[1],
                         stats[2], n["top_contexts"].empty() ? "" : n["top_contexts"][0]["context"].get<std::string>()});
    }
    print_aligned(table, 2);
    std::printf("wrote %s\n", o.out.c_str());
}

void run(const Options& o) {
    if (o.set.empty() && o.candidates.empty()) usage_fail("--set", "give the neurons: --set S.json or --candidates C.json");
    if (!o.set.empty() && !o.candidates.empty()) usage_fail("--set", "give the neurons one way: --set S.json or --candidates C.json, not both");
    if (o.model.empty() == o.policy.empty()) usage_fail("--policy", "give --policy DIR (a policy's episodes) or MODEL_DIR --text-file F");
    if (!o.model.empty()) {
        if (o.text_file.empty()) usage_fail("--text-file", "a MODEL_DIR's evidence is read over the lines of a text file");
        if (openvla_options_given(o.openvla)) usage_fail("--unnorm-key", "--unnorm-key, --center-crop and --activations apply to an OpenVLA --policy's episodes");
        if (dist::ranks() > 1) fail("evidence of a text: runs as one process (start it without mpirun)");
        return run_text(o);
    }
    steer::EvidenceParams p = o.params;
    std::unique_ptr<vla::PolicyModel> model;
    sim::Suite suite;
    dist::collective([&] {
        suite = sim::Suite::chosen(o.suite, o.suite_file);
        p.suite_file = o.suite_file;
        p.tasks = steer::selected_tasks(o.task, suite);
        const IndexRange range = parse_range("--seeds", o.seeds);
        if (range.end > 1000) fail("--seeds: '", o.seeds, "': seeds 1000 and up are the policy's training seeds; use 0-999");
        for (int64_t s = range.begin; s < range.end; ++s) p.seeds.push_back(static_cast<uint64_t>(s));
        model = vla::policy_open(o.policy, o.openvla, dist::cores_per_unit(static_cast<int64_t>(p.tasks.size() * p.seeds.size()), p.threads));
        if (!dynamic_cast<const vla::VlaModel*>(model.get())) p.openvla = o.openvla;
        model->check_suite(suite);
        read_neurons(o, model->checkpoint(), p);
    });
    Progress progress(cat("evidence ", suite.name), p.tasks.size() * p.seeds.size(), "episodes", 1.0, o.quiet || !dist::is_root());
    const nlohmann::ordered_json e = steer::evidence_json(*model, suite, p, [&] { progress.advance(); });
    progress.finish();
    if (!dist::is_root()) return;
    json_write_file(o.out, e, -1);
    size_t steps = 0;
    for (const auto& ep : e["episodes"]) steps += ep["height_m"].size();
    std::printf("%zu episodes, %zu steps; each neuron's activation at the prompt's end, against what the policy did:\n",
                e["episodes"].size(), steps);
    std::vector<std::vector<std::string>> table = {{"neuron", "word", "mean", "std", "r(cmd x)", "r(cmd y)", "r(cmd z)", "r(height)",
                                                    "r(speed)", "r along its word", "its top step said"}};
    // Correlations to 2 places (n/a: a constant series, the file's null); the activation's mean
    // and spread to 3 significant digits, whatever the model's scale.
    auto r = [](const nlohmann::ordered_json& v) {
        if (v.is_null() || std::isnan(v.get<double>())) return std::string("n/a");
        char buf[16];
        std::snprintf(buf, sizeof buf, "%+.2f", v.get<double>());
        return std::string(buf);
    };
    auto g = [](const char* format, double v) {
        char buf[24];
        std::snprintf(buf, sizeof buf, format, v);
        return std::string(buf);
    };
    for (const auto& n : e["neurons"]) {
        const auto& c = n["correlation"];
        std::string said;
        if (!n["top_steps"].empty())
            for (const auto& w : n["top_steps"][0]["phrase"]) said += (said.empty() ? "" : " ") + w.get<std::string>();
        table.push_back({cat("L", n["layer"].get<int64_t>(), ":", n["index"].get<int64_t>()), n["word"].get<std::string>(),
                         g("%+.3g", n["mean"].get<double>()), g("%.3g", n["std"].get<double>()), r(c["command_x"]), r(c["command_y"]),
                         r(c["command_z"]), r(c["height"]), r(c["speed"]),
                         n.contains("axis") ? cat(r(n["axis_correlation"]), " (", n["axis"].get<std::string>(), ")") : "",
                         said});
    }
    print_aligned(table, 2);
    std::printf("r along its word: the correlation with the command along the word's axis, signed by the word (right is -y): "
                "positive when the neuron rises as the policy moves that way\n");
    std::printf("wrote %s\n", o.out.c_str());
}

}  // namespace

void add_evidence_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("evidence", "Every listed neuron's activation at every step of the policy's episodes, beside the "
                                               "phrase it said, its command, height and speed (or at every token of a text's "
                                               "lines); per neuron its distribution, top steps or contexts, and correlations");
    static Options o;
    cmd->add_option("model", o.model, "A checkpoint folder, for the evidence of a text (--text-file)");
    cmd->add_option("--text-file", o.text_file, "With MODEL_DIR: the lines (one text each) whose every token is read");
    cmd->add_option("--policy", o.policy, "A policy, for its episodes: the embedded policy's folder (models/minivla) or an OpenVLA checkpoint");
    cmd->add_option("--set", o.set, "The neurons of a set (interp.neuron_set/1)");
    cmd->add_option("--candidates", o.candidates, "Or every candidate of a match (interp.candidates/1)");
    auto* suite = cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal or long")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)")->excludes(suite);
    cmd->add_option("--task", o.task, "One task, by name or 0-based index (default: every task)");
    cmd->add_option("--seeds", o.seeds, "Episodes from the seeds A-B (inclusive), below 1000")->capture_default_str();
    cmd->add_option("--top-steps", o.params.top_steps, "Top-activating steps (or contexts) kept per neuron")->capture_default_str()->check(positive());
    cmd->add_option("--bins", o.params.bins, "Bins of each neuron's histogram")->capture_default_str()->check(positive());
    add_threads_option(cmd, o.params.threads, "Episodes run side by side (with --text-file: the forward passes' threads)");
    add_openvla_options(cmd, o.openvla, "With an OpenVLA --policy");
    cmd->add_option("-o,--out", o.out, "The evidence file (interp.evidence/1)")->required()->check(output_path(Output::file));
    cmd->add_flag("-q,--quiet", o.quiet, "No progress bar");
    cmd->footer("\nExamples:\n"
                "  interp evidence --policy models/minivla --candidates demo/candidates.json --suite goal --seeds 0-9 --out evidence.json\n"
                "  mpirun -n 4 interp evidence --policy models/minivla --set set.json --suite long --seeds 0-49 --out e.json\n"
                "  mpirun -n 8 interp evidence --policy /data/openvla-7b --set set.json --suite goal --task 0 --seeds 0-7 --out e.json\n"
                "  interp evidence /data/openvla-7b --candidates candidates.json --text-file instructions.txt --out e.json\n"
                "\nA neuron's activation at a step is read where the prompt ends (where the phrase's first word, or OpenVLA's first\n"
                "action token, is predicted), before any hook, with the policy acting unsteered; OpenVLA's first 10 steps (LIBERO's\n"
                "wait) do not ask the model and are not recorded. Correlations are Pearson's over every step of every episode.\n");
    cmd->callback([] {
        o.params.threads = thread_count(o.params.threads);
        run(o);
    });
}

}  // namespace interp::cli
