// An approximate nearest-neighbour index over neuron embeddings, for interactive and
// neuron-to-neuron queries. Queries are token mixtures (a word's token, the mean of a word's
// pieces, or another neuron's top tokens with their probabilities), and so are neurons:
// sem_n = sum_j p[n][j] e(w_j). The index holds three things:
//
//   - the token Gram matrix G = E E^T (V x V, f16), so that s[w] = e(w) . q for a query of L
//     tokens is L rows of G added up (no pass over the d-dimensional embeddings), and a
//     candidate's exact cosine is k lookups into s;
//   - posting lists, token -> the neurons whose top-k hold it: a query's own tokens, and the
//     tokens nearest to it, name the neurons that share its vocabulary;
//   - hnswlib's HNSW graph over 256-dimensional random sketches of sem (sem R = sum p (e R)),
//     which finds neurons close in meaning that share no token with the query.
//
// Candidates from the graph and the posting lists are scored exactly and the best k returned.
// Persisted as PREFIX.hnsw (hnswlib's format), PREFIX.tokens.safetensors (sketches, Gram matrix,
// posting lists) and PREFIX.json (schema interp.index/1, parameters, the identity of the cache
// indexed, sizes and hashes). An index made for another cache is refused as stale.
//
// The token tables (sketches, Gram matrix, posting lists) are the same bytes for any thread count
// and any number of MPI ranks: under MPI (src/dist) they are computed in blocks shared out over the
// ranks and gathered on rank 0, which alone builds the graph. The graph is reproducible at one
// thread; with more, hnswlib inserts rows in parallel, and the links it makes depend on timing.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "embeddings/mixture-search.h"

namespace interp::embeddings {

struct NeuronIndexParams {
    int64_t sketch_dim = 256;      // r
    int64_t M = 16;                // HNSW links per node
    int64_t ef_construction = 200;
    uint64_t seed = 1;             // of R and of the graph's levels
};

class NeuronIndex {
public:
    ~NeuronIndex();
    NeuronIndex(NeuronIndex&&) noexcept;
    NeuronIndex& operator=(NeuronIndex&&) noexcept;

    // Builds the index over every row. `progress(n)` is told as rows are added to the graph.
    // Under MPI every rank calls it (its steps are collective, dist::collective and dist::gather)
    // and shares the tables' work; rank 0 gets the index, every other rank an index without a
    // graph, which save() and search() refuse.
    static NeuronIndex build(const MixtureRows& m, const TokenEmbeddings& e, const NeuronIndexParams& params,
                             int threads, const std::function<void(int64_t)>& progress = {});

    // Writes the three files atomically; `identity` names the cache (and model) indexed.
    void save(const std::string& prefix, const std::string& identity) const;
    // Loads an index saved by save(); throws Error when its files are missing, damaged, of another
    // version, or made for another cache ("stale: rebuild it with interp index build").
    static NeuronIndex load(const std::string& prefix, const std::string& identity);

    // The k rows nearest to q by cosine, scored exactly, among the `graph_candidates` nearest in
    // sketch space and the rows sharing the query's (or its nearest) tokens, at most
    // `posting_cap` of those.
    std::vector<Hit> search(const MixtureRows& m, const TokenMixture& q, int64_t k, int64_t graph_candidates = 64,
                            int64_t posting_cap = 65536) const;

    const NeuronIndexParams& params() const;
    int64_t size() const;

private:
    struct Impl;
    explicit NeuronIndex(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace interp::embeddings
