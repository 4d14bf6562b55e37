// interp filter: candidates -> neuron set, by a person's decisions, the automatic purity
// suggestion, or both (decisions first). interp set show: print a neuron set.
#include <cstdio>

#include "cli/commands.h"
#include "core/error.h"
#include "core/json-file.h"
#include "interp/neuron-set.h"

namespace interp::cli {

void print_neuron_rows(const nlohmann::json& neurons, bool with_decision);  // match.cpp

namespace {

void print_set(const nlohmann::json& set, const std::string& path) {
    const auto& subject = set["concept"];
    std::printf("neuron set %s: concept %s, %zu neurons (of %zu candidates considered)\n", path.c_str(),
                subject.value("name", "?").c_str(), set["neurons"].size(), set.value("considered", nlohmann::json::array()).size());
    std::printf("model %s (%s)\n\n", set["model"].value("dir", "?").c_str(), set["model"].value("fingerprint", "?").c_str());
    print_neuron_rows(set["neurons"], true);
    int people = 0, rejected = 0;
    for (const auto& c : set.value("considered", nlohmann::json::array())) {
        people += c.value("decided_by", "") == "person";
        rejected += c.value("decision", "") == "reject";
    }
    std::printf("\n%d decisions by a person, %d candidates rejected\n", people, rejected);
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
    cmd->add_option("-o,--out", o.out, "Neuron set to write (interp.neuron_set/1 JSON)")->required();
    cmd->add_flag("-q,--quiet", o.quiet, "Print nothing but errors");
    cmd->callback([] {
        const nlohmann::json candidates = json_read_file(o.candidates);
        std::vector<Decision> decisions;
        if (!o.decisions.empty()) decisions = decisions_load(o.decisions);
        o.params.decisions_path = o.decisions;
        const nlohmann::ordered_json set = filter_candidates(candidates, o.candidates, decisions, o.params);
        json_write_file(o.out, set);
        if (!o.quiet) print_set(set, o.out);
    });

    auto* set_cmd = app.add_subcommand("set", "Neuron sets");
    set_cmd->require_subcommand(1);
    auto* show = set_cmd->add_subcommand("show", "Print a neuron set; with --model, check it fits that model");
    static std::string set_path, model;
    show->add_option("SET", set_path, "Neuron set file")->required();
    show->add_option("--model", model, "Check the set against this checkpoint (fingerprint and shape)");
    show->callback([] {
        const nlohmann::json set = json_read_file(set_path);
        check_neuron_file(set, set_path, "interp.neuron_set/1");
        if (!model.empty()) check_neurons_fit(set, set_path, Checkpoint(model));
        print_set(set, set_path);
    });
}

}  // namespace interp::cli
