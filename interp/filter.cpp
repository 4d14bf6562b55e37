#include "interp/filter.h"

#include <cstdio>
#include <map>
#include <utility>

#include "core/error.h"
#include "core/json-file.h"

namespace interp {

namespace {

std::string fixed3(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return buf;
}

// Why --auto decided a candidate as it did.
std::string automatic_reason(const Neuron& n, const MatchSettings& match) {
    return cat("automatic: purity ", fixed3(n.purity), ", cosine ", fixed3(n.cosine),
               n.suggest_keep ? " (both at or above" : " (keeping needs", " purity ", match.keep_purity, " and cosine ",
               match.keep_cosine, ")");
}

void check_decisions_are_candidates(const Candidates& cand, const std::string& path, const std::vector<Decision>& decisions,
                                    const std::string& decisions_path) {
    for (const auto& d : decisions) {
        bool found = false;
        for (const auto& n : cand.neurons) found = found || (n.layer == d.layer && n.index == d.index);
        if (!found) fail(decisions_path, ": neuron ", neuron_name(d.layer, d.index), " is not among the candidates in ", path);
    }
}

}  // namespace

std::vector<Decision> decisions_load(const std::string& path) {
    const nlohmann::json j = json_read_file(path);
    if (!j.is_array()) fail(path, ": not a JSON list of decisions ([{\"layer\": 17, \"index\": 3, \"decision\": \"reject\", \"reason\": \"...\"}])");
    std::vector<Decision> out;
    std::map<std::pair<int64_t, int64_t>, size_t> seen;
    for (size_t i = 0; i < j.size(); ++i) {
        const std::string where = cat(path, ": entry ", i + 1);
        Decision d;
        d.layer = json_get_int(j[i], "layer", where);
        d.index = json_get_int(j[i], "index", where);
        const std::string verdict = json_get_string(j[i], "decision", where);
        if (verdict != "keep" && verdict != "reject")
            fail(where, ": decision '", verdict, "' must be \"keep\" or \"reject\"");
        d.keep = verdict == "keep";
        if (j[i].contains("reason")) d.reason = json_get_string(j[i], "reason", where);
        auto [it, inserted] = seen.emplace(std::make_pair(d.layer, d.index), i + 1);
        if (!inserted) fail(where, ": neuron ", neuron_name(d.layer, d.index), " already decided in entry ", it->second);
        out.push_back(std::move(d));
    }
    return out;
}

NeuronSet filter_candidates(const Candidates& cand, const std::string& path, const std::vector<Decision>& decisions,
                            const FilterParams& p) {
    if (p.keep < 1) fail("filter: --keep must be at least 1");
    check_decisions_are_candidates(cand, path, decisions, p.decisions_path);
    if (decisions.empty() && !p.automatic) fail("filter: give --decisions FILE, --auto, or both");
    std::map<std::pair<int64_t, int64_t>, const Decision*> by_neuron;
    for (const auto& d : decisions) by_neuron[{d.layer, d.index}] = &d;

    NeuronSet set;
    set.model = cand.model;
    set.subject = cand.subject;
    set.queries = cand.queries;
    set.candidates_path = path;
    set.decisions_path = p.decisions_path;
    set.keep = p.keep;
    set.automatic = p.automatic;
    set.match = cand.parameters;
    set.manual_decisions = decisions;
    for (Neuron n : cand.neurons) {  // already ranked by cosine, best first
        auto it = by_neuron.find({n.layer, n.index});
        if (it != by_neuron.end()) {
            n.decision = it->second->keep ? Verdict::keep : Verdict::reject;
            n.reason = it->second->reason;
            n.decided_by = "person";
        } else if (p.automatic) {
            n.decision = n.suggest_keep ? Verdict::keep : Verdict::reject;
            n.reason = automatic_reason(n, cand.parameters);
            n.decided_by = "auto";
        } else {
            n.decision = Verdict::undecided;
            n.reason.clear();
            n.decided_by = "nobody";
        }
        n.in_set = n.decision == Verdict::keep && static_cast<int64_t>(set.neurons.size()) < p.keep;
        if (n.in_set) set.neurons.push_back(n);
        set.considered.push_back(std::move(n));
    }
    return set;
}

}  // namespace interp
