// interp filter: candidates -> neuron set, by a person's decisions, the automatic purity
// suggestion, or both (decisions first). interp set show: print a neuron set.
#include <cstdio>

#include "interp/filter.h"
#include "interp/match.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/core/error.h"

namespace interp::cli {

void print_neuron_rows(const std::vector<Neuron>& neurons, bool with_decision);  // match.cpp

namespace {

void print_set(const NeuronSet& set, const std::string& path) {
    std::printf("neuron set %s: concept %s, %zu %s (of %zu candidates considered)\n", path.c_str(),
                set.subject.name.empty() ? "?" : set.subject.name.c_str(), set.neurons.size(),
                set.neurons.size() == 1 ? "neuron" : "neurons", set.considered.size());
    std::printf("model %s (%s)\n\n", set.model.dir.empty() ? "?" : set.model.dir.c_str(), set.model.fingerprint.c_str());
    print_neuron_rows(set.neurons, true);
    int people = 0, rejected = 0, undecided = 0;
    std::string left_out;  // kept, but the set was full
    for (const Neuron& c : set.considered) {
        people += c.decided_by == "person";
        rejected += c.decision == Verdict::reject;
        undecided += c.decision == Verdict::undecided;
        if (c.decision == Verdict::keep && !c.in_set) left_out += cat(left_out.empty() ? "" : ", ", neuron_name(c.layer, c.index));
    }
    const auto count = [](int n, const char* one, const char* many) { return cat(n, " ", n == 1 ? one : many); };
    std::printf("\n%s by a person, %s rejected, %s undecided\n", count(people, "decision", "decisions").c_str(),
                count(rejected, "candidate", "candidates").c_str(), count(undecided, "candidate", "candidates").c_str());
    if (!left_out.empty()) std::printf("kept but left out, the set being full at --keep %lld: %s\n", static_cast<long long>(set.keep), left_out.c_str());
}

}  // namespace

void add_filter_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("filter", "Turn candidates into a neuron set: keep or reject each (by --decisions, "
                                             "--auto, or both) and keep the strongest accepted ones");
    struct Options {
        std::string candidates, decisions, out;
        FilterParams params;
        bool quiet = false;
    };
    static Options o;
    cmd->add_option("CANDIDATES", o.candidates, "Candidates file from interp match")->required();
    cmd->add_option("--decisions", o.decisions,
                    "JSON list of decisions: [{\"layer\": 9, \"index\": 117, \"decision\": \"keep\"|\"reject\", \"reason\": \"...\"}]");
    cmd->add_flag("--auto", o.params.automatic, "Decide the candidates nobody decided by their purity suggestion");
    cmd->add_option("--keep", o.params.keep, "Neurons in the set")->capture_default_str();
    cmd->add_option("-o,--out", o.out, "Neuron set to write (interp.neuron_set/1 JSON)")->required()->check(output_path(Output::file));
    cmd->add_flag("-q,--quiet", o.quiet, "Print nothing but errors");
    cmd->callback([] {
        if (o.decisions.empty() && !o.params.automatic) usage_fail("--decisions", "give --decisions FILE, --auto, or both");
        if (o.params.keep < 1) usage_fail("--keep", "must be at least 1");
        const Candidates candidates = candidates_read(o.candidates);
        std::vector<Decision> decisions;
        if (!o.decisions.empty()) decisions = decisions_read(o.decisions);
        o.params.decisions_path = o.decisions;
        const NeuronSet set = filter_candidates(candidates, o.candidates, decisions, o.params);
        neuron_set_write(o.out, set);
        if (!o.quiet) print_set(set, o.out);
    });

    auto* set_cmd = app.add_subcommand("set", "Neuron sets");
    set_cmd->require_subcommand(1);
    auto* show = set_cmd->add_subcommand("show", "Print a neuron set; with --model, check it fits that model");
    static std::string set_path, model;
    show->add_option("SET", set_path, "Neuron set file")->required();
    show->add_option("--model", model, "Check the set against this checkpoint (fingerprint and shape)");
    show->callback([] {
        const NeuronSet set = neuron_set_read(set_path);
        if (!model.empty()) neurons_check_fit(set.model, set.neurons, set_path, model_info(model::Checkpoint(model)));
        print_set(set, set_path);
    });
}

}  // namespace interp::cli
