// Polysemantic filtering (docs/DESIGN.md, pipeline stage 4): candidates -> neuron set, by a person's decisions,
// the automatic purity suggestion, or both (a person's decision wins). The strongest accepted
// candidates (at most `keep`) form the set; every candidate is kept in `considered`.
#pragma once

#include <string>
#include <vector>

#include "interp/neuron-set.h"

namespace interp {

// Throws Error "DECISIONS_PATH: decisions[i]: neuron L:N is not among the candidates in
// CANDIDATES_PATH" for the first decision on a neuron that is not a candidate.
void decisions_check_candidates(const std::vector<Decision>& decisions, const std::string& decisions_path,
                                const Candidates& candidates, const std::string& candidates_path);

struct FilterParams {
    int64_t keep = 10;            // neurons in the set (the paper keeps 10)
    bool automatic = false;       // decide the candidates no person decided by the purity suggestion
    std::string decisions_path;   // where the decisions came from, recorded in the set
};

// Builds the neuron set. Throws Error when a decision names a neuron that is not a candidate,
// when neither decisions nor --auto decide anything, or when no candidate is kept (an empty set
// would steer nothing).
NeuronSet filter_candidates(const Candidates& candidates, const std::string& candidates_path,
                            const std::vector<Decision>& decisions, const FilterParams& params);

}  // namespace interp
