// Concept matching (docs/DESIGN.md, pipeline stage 3): for each query of a concept, the k neurons whose semantic
// embeddings are nearest by cosine, over every projected layer; the candidates are their union,
// ranked by cosine. Each candidate also gets a purity score: the share of its top-k probability
// mass on tokens close to the concept (cosine of the token's embedding to a query >= a threshold;
// a word split into several pieces does not count its own pieces), the automatic help for
// spotting polysemantic neurons.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "embeddings/neuron-search.h"
#include "interp/concepts.h"
#include "interp/neuron-set.h"
#include "interp/projection-cache.h"
#include "src/model/checkpoint.h"

namespace interp {

struct MatchParams {
    int64_t k = 5;               // neighbours per query (Haon et al.: 5)
    double token_cosine = 0.4;   // a top token counts as on-concept when its embedding is this close to a query
    double keep_purity = 0.75;   // suggested keep: purity at least this...
    double keep_cosine = 0.5;    // ...and cosine at least this
    int threads = 0;
};

struct MatchResult {
    Concept subject;  // the concept matched
    std::vector<ConceptQuery> queries;
    MatchParams params;
    std::string search;                 // "exact" or "index": how the nearest neurons were found
    std::vector<Neuron> candidates;     // ranked by descending cosine
};

// The search over a cache's neurons, chosen once when the cache is opened (embeddings/neuron-search.h):
// the index beside it is CACHE.index.*. The search refers to `cache`, which must outlive it.
std::unique_ptr<embeddings::NeuronSearch> search_open(embeddings::SearchChoice choice, const ProjectionCache& cache,
                                                      const model::Checkpoint& ck, int threads = 0);

// The candidates of `subject`: the k nearest neurons of each query as `search` finds them, with
// their exact cosines to every query and their purity. `search` must be over `cache`.
MatchResult match_concept(const ProjectionCache& cache, const model::Checkpoint& ck, const embeddings::NeuronSearch& search,
                          const Concept& subject, const MatchParams& params);

// The model a file is made for, as the neuron files record it.
ModelInfo model_info(const model::Checkpoint& ck);
// A match as the candidates file holds it.
Candidates candidates_of(const MatchResult& match, const model::Checkpoint& ck, const ProjectionCache& cache);

}  // namespace interp
