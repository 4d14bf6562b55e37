// Concept matching (DESIGN.md step 3): for each query of a concept, the k neurons whose semantic
// embeddings are nearest by cosine, over every projected layer; the candidates are their union,
// ranked by cosine. Each candidate also gets a purity score: the share of its top-k probability
// mass on tokens close to the concept (cosine of the token's embedding to a query >= a threshold),
// the automatic help for spotting polysemantic neurons.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "interp/concepts.h"
#include "interp/projection-cache.h"
#include "model/checkpoint.h"

namespace interp {

struct MatchParams {
    int64_t k = 5;               // neighbours per query (Haon et al.: 5)
    double token_cosine = 0.4;   // a top token counts as on-concept when its embedding is this close to a query
    double keep_purity = 0.75;   // suggested keep: purity at least this...
    double keep_cosine = 0.5;    // ...and cosine at least this
    int threads = 0;
};

struct TopToken {
    int32_t id = 0;
    std::string piece;
    float prob = 0;
    bool on_concept = false;
};

struct Candidate {
    int64_t layer = 0, index = 0, flat = 0;
    std::string matched_word;    // the query it is nearest to
    float cosine = 0;            // to that query
    std::vector<float> cosines;  // to every query, in query order
    float purity = 0;
    bool suggest_keep = false;
    std::vector<TopToken> top_tokens;
};

struct MatchResult {
    Concept subject;  // the concept matched
    std::vector<ConceptQuery> queries;
    MatchParams params;
    std::vector<Candidate> candidates;  // by descending cosine
};

// The checkpoint's embed_tokens as the embeddings module sees it.
TokenEmbeddings token_embeddings(const Checkpoint& ck);

MatchResult match_concept(const ProjectionCache& cache, const Checkpoint& ck, const Concept& subject,
                          const MatchParams& params);

}  // namespace interp
