// How well an approximate search agrees with the exact one: recall@k (the share of the exact k
// nearest rows that the approximate search also returns) over a sample of queries, with the time
// each search takes per query. `interp index recall` and bench/search report these.
#pragma once

#include <cstdint>
#include <vector>

#include "embeddings/neuron-search.h"

namespace interp::embeddings {

// `count` single-token queries drawn uniformly from tokens [0, tokens), with `seed`.
std::vector<TokenMixture> sample_token_queries(int64_t count, int64_t tokens, uint64_t seed);
// `count` neuron-to-neuron queries: rows of `m` drawn uniformly, as their own token mixtures.
std::vector<TokenMixture> sample_row_queries(const MixtureRows& m, int64_t count, uint64_t seed);

// Each query's k nearest rows by `search`, and the milliseconds each query took.
struct Answers {
    std::vector<std::vector<Hit>> hits;
    std::vector<double> ms;
};
Answers answers_of(const NeuronSearch& search, const std::vector<TokenMixture>& queries, int64_t k);

struct Recall {
    double mean = 1, min = 1;  // over the queries; a query with no reference hit counts as 1
};
// The recall of `found` against `reference` (the same queries, in the same order).
Recall recall_of(const Answers& found, const Answers& reference);

// The q-quantile (0..1) of a sample, by nearest rank; 0 for an empty one.
double percentile(std::vector<double> v, double q);

}  // namespace interp::embeddings
