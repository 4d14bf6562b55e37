// Exact nearest-neighbour search over neuron embeddings that are sparse mixtures of token
// embeddings, as the projection cache stores them: sem_n = sum_j p[n][j] e(ids[n][j]). Since
// cos(q, sem_n) = sum_j p[n][j] (e(ids[n][j]) . q) / (|q| |sem_n|), one product of the token
// embeddings with the query (done by the caller, who holds the model) turns every neuron's cosine
// into k lookups: exact, and without materialising sem (N x d) at all. This is the reference
// answer that approximate indexes are measured against.
#pragma once

#include <cstdint>
#include <vector>

#include "src/core/dtype.h"

namespace interp::embeddings {

// The token embedding matrix e (rows = vocabulary, dim = d_model) as stored: a view into the
// checkpoint's memory map, in its own dtype.
struct TokenEmbeddings {
    const uint8_t* data = nullptr;
    DType dtype = DType::F32;
    int64_t rows = 0;
    int64_t dim = 0;
    void row(int64_t r, float* out) const { convert_to_f32(dtype, data + dtype_bytes(dtype, r * dim), out, dim); }
};

// Rows of mixture weights, row-major [rows, k]; pointers into a projection cache.
struct MixtureRows {
    int64_t rows = 0;
    int64_t k = 0;
    const int32_t* ids = nullptr;    // token ids
    const float* probs = nullptr;    // their weights
    const float* norms = nullptr;    // |sem_n|
};

// A query: tokens and their weights; its vector is sum_i weights[i] e(ids[i]) (a word's token,
// the mean of a word's pieces, or a neuron's top tokens with their probabilities).
struct TokenMixture {
    std::vector<int32_t> ids;
    std::vector<float> weights;
};

// Row n of a cache as a query (a neuron-to-neuron search).
TokenMixture token_mixture_of_row(const MixtureRows& m, int64_t row);

// The d-dimensional vector of a query.
std::vector<float> token_mixture_vector(const TokenEmbeddings& e, const TokenMixture& q);

struct Hit {
    int64_t row = 0;
    float score = 0;  // cosine
};

// out[n] = cos(q, sem_n) for every row, given token_scores[w] = e(w) . q / |q| for every token id.
// Rows whose sem is zero get cosine 0.
void mixture_cosines(const MixtureRows& m, const float* token_scores, float* out, int threads);

// The k highest scores, best first (ties: lower row first).
std::vector<Hit> top_hits(const float* scores, int64_t n, int64_t k);

// The k rows nearest to a d-dimensional query q by exact cosine, over every row: e(w) . q for the
// whole vocabulary, then mixture_cosines. The reference for approximate search.
std::vector<Hit> exact_search(const MixtureRows& m, const TokenEmbeddings& e, const float* q, int64_t k, int threads);

// sem of one row, materialised (d values): the query vector of a neuron-to-neuron search.
void mixture_vector(const MixtureRows& m, const TokenEmbeddings& e, int64_t row, float* out);

// Exact cosines of a d-dimensional query q to the given rows only, computing e(w) . q just for the
// tokens those rows use: the re-ranking step behind an approximate index.
std::vector<Hit> rerank_exact(const MixtureRows& m, const TokenEmbeddings& e, const float* q,
                              const std::vector<int64_t>& rows, int64_t k);

}  // namespace interp::embeddings
