// Candidate lists and neuron sets as JSON (DESIGN.md formats), and polysemantic filtering.
//
//   interp.candidates/1  the output of matching: model fingerprint and shape, the concept and its
//                        queries, parameters, and `neurons` (layer, index, flat, matched_token,
//                        cosine, cosines, purity, suggested, top_tokens).
//   interp.neuron_set/1  the set to steer: `neurons` (the strongest accepted candidates, same
//                        fields) and `considered` (every candidate with its decision, reason and
//                        who decided), plus the manual decisions verbatim. Nothing a person
//                        decided is dropped on the way.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "interp/match.h"
#include "interp/projection-cache.h"
#include "model/checkpoint.h"

namespace interp {

nlohmann::ordered_json candidates_json(const MatchResult& match, const Checkpoint& ck, const ProjectionCache& cache);

// A person's verdict on one neuron: {"layer", "index", "decision": "keep"|"reject", "reason"}.
struct Decision {
    int64_t layer = 0, index = 0;
    bool keep = false;
    std::string reason;
};

// Reads a decisions file (a JSON list); throws Error naming the file and the entry at fault.
std::vector<Decision> decisions_load(const std::string& path);

struct FilterParams {
    int64_t keep = 10;            // neurons in the set (the paper keeps 10)
    bool automatic = false;       // decide the candidates no person decided by the purity suggestion
    std::string decisions_path;   // where the decisions came from, recorded in the set
};

// Builds the neuron set from a candidates file's JSON. Throws Error when a decision names a neuron
// that is not a candidate, or when neither decisions nor --auto decide anything.
nlohmann::ordered_json filter_candidates(const nlohmann::json& candidates, const std::string& candidates_path,
                                         const std::vector<Decision>& decisions, const FilterParams& params);

// Checks a candidates or neuron-set file's JSON; throws Error naming `path` when the schema is not
// `schema` or a neuron entry is malformed.
void check_neuron_file(const nlohmann::json& j, const std::string& path, const std::string& schema);

// Throws Error unless the file was made for this checkpoint (fingerprint) and every neuron exists in it.
void check_neurons_fit(const nlohmann::json& j, const std::string& path, const Checkpoint& ck);

}  // namespace interp
