// An approximate nearest-neighbour index over neuron embeddings, for interactive and
// neuron-to-neuron queries: hnswlib's HNSW graph over low-dimensional sketches of the semantic
// embeddings, answers re-ranked by exact cosine (mixture-search.h).
//
// A sketch is sem_n projected by a seeded Gaussian matrix R (d x r, r = 256 by default):
// sem_n R = sum_j p_j (e(w_j) R), so only the vocabulary is projected (V x d x r once) and each
// neuron's sketch is k lookups; unit-normalised, inner product is cosine in sketch space. The index
// returns `candidates` neighbours in sketch space; exact cosines order them and keep k.
//
// Persisted as PREFIX.hnsw (hnswlib's format) beside PREFIX.json (schema interp.index/1, the
// parameters, the identity of the cache it indexes, and the size and hash of PREFIX.hnsw). An
// index whose cache identity differs from the cache at hand is refused as stale.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "embeddings/mixture-search.h"

namespace interp {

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

    // Builds the index over every row. `progress(n)` is told as rows are added.
    static NeuronIndex build(const MixtureRows& m, const TokenEmbeddings& e, const NeuronIndexParams& params,
                             int threads, const std::function<void(int64_t)>& progress = {});

    // Writes PREFIX.hnsw and PREFIX.json atomically; `identity` names the cache (and model) indexed.
    void save(const std::string& prefix, const std::string& identity) const;
    // Loads an index saved by save(); throws Error when its files are missing, damaged, of another
    // version, or made for another cache (identity differs: "stale, rebuild with interp index build").
    static NeuronIndex load(const std::string& prefix, const std::string& identity, const TokenEmbeddings& e);

    // The k rows nearest to the d-dimensional query q by exact cosine, among the `candidates`
    // nearest in sketch space (ef = max(candidates, ef_search)).
    std::vector<Hit> search(const MixtureRows& m, const TokenEmbeddings& e, const float* q, int64_t k,
                            int64_t candidates, int64_t ef_search = 0) const;
    // The candidates alone, nearest first in sketch space (for measuring the graph's own recall).
    std::vector<int64_t> search_sketch(const TokenEmbeddings& e, const float* q, int64_t candidates,
                                       int64_t ef_search = 0) const;

    const NeuronIndexParams& params() const;
    int64_t size() const;

private:
    struct Impl;
    explicit NeuronIndex(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace interp
