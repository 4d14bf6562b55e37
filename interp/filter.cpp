#include "interp/filter.h"

#include <cstdio>
#include <map>
#include <set>
#include <utility>

#include "src/core/error.h"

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

}  // namespace


void decisions_check_candidates(const std::vector<Decision>& decisions, const std::string& decisions_path,
                                const Candidates& candidates, const std::string& candidates_path) {
    std::set<std::pair<int64_t, int64_t>> known;
    for (const auto& n : candidates.neurons) known.emplace(n.layer, n.index);
    for (size_t i = 0; i < decisions.size(); ++i)
        if (!known.count({decisions[i].layer, decisions[i].index}))
            fail(decisions_path, ": decisions[", i, "]: neuron ", neuron_name(decisions[i].layer, decisions[i].index),
                 " is not among the candidates in ", candidates_path);
}

NeuronSet filter_candidates(const Candidates& cand, const std::string& path, const std::vector<Decision>& decisions,
                            const FilterParams& p) {
    if (p.keep < 1) fail("filter: --keep must be at least 1");
    decisions_check_candidates(decisions, p.decisions_path, cand, path);
    if (decisions.empty() && !p.automatic) {
        if (!p.decisions_path.empty()) fail(p.decisions_path, ": holds no decisions: decide some candidates, or add --auto");
        fail("filter: give --decisions FILE, --auto, or both");
    }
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
        n.in_set = false;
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
        set.considered.push_back(std::move(n));
    }
    // The set takes a person's keeps first, then --auto's, each by cosine, up to `keep`; its
    // neurons stay in the candidates' order, as the PID and RL files made on it record them.
    int64_t chosen = 0;
    for (const bool by_person : {true, false})
        for (Neuron& n : set.considered)
            if (n.decision == Verdict::keep && (n.decided_by == "person") == by_person && chosen < p.keep) n.in_set = true, ++chosen;
    for (const Neuron& n : set.considered)
        if (n.in_set) set.neurons.push_back(n);
    if (set.neurons.empty()) {
        // A set of nothing would steer nothing: say why, and write none.
        int64_t rejected = 0, undecided = 0;
        for (const Neuron& n : set.considered) (n.decision == Verdict::reject ? rejected : undecided) += 1;
        fail(path, ": no candidate was kept (", rejected, " rejected, ", undecided, " undecided), so no set is written",
             p.automatic ? cat("; --auto keeps purity >= ", cand.parameters.keep_purity, " and cosine >= ", cand.parameters.keep_cosine) : "",
             ": keep at least one");
    }
    return set;
}

}  // namespace interp
