// The read-only side of the workbench: the checkpoint and its projection cache, and the queries
// the panels ask of them — a neuron's top tokens, its nearest neighbours, the neurons that promote
// a token, a concept matched afresh. Each query runs once when the person asks (a button, Enter,
// a new selection) and its answer is kept by the caller; nothing here runs per frame.
// Nearest-neuron queries and matches ask one search, chosen when the workspace opens: the hnswlib
// index beside the cache (CACHE.index.*, from `interp index build`) when there is one for this
// cache, and exact search otherwise.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "interp/match.h"

namespace interp::ui {

struct NeuronHit {
    int64_t layer = 0, index = 0;
    float cosine = 0;
};

struct PieceProb {
    int32_t id = 0;
    std::string piece;
    float prob = 0;
};

class Workspace {
public:
    // Opens both and checks that the cache was computed from this model; throws Error otherwise.
    Workspace(const std::string& model_dir, const std::string& cache_path);
    ~Workspace();

    const model::Checkpoint& checkpoint() const;
    const ProjectionCache& cache() const;
    // "index" or "exact": how nearest-neuron queries are answered.
    std::string search_mode() const;

    bool in_cache(int64_t layer, int64_t index) const;
    std::vector<PieceProb> top_tokens(int64_t layer, int64_t index) const;
    // The k tokens its value vector pushes down most, lowest logit first, read as the cache read
    // the top ones (raw, or through model.norm): one f32 product with the output matrix.
    struct PieceLogit {
        int32_t id = 0;
        std::string piece;
        float logit = 0;
    };
    std::vector<PieceLogit> bottom_tokens(int64_t layer, int64_t index, int k) const;
    // The k neurons nearest to this one by cosine of semantic embeddings, itself left out.
    std::vector<NeuronHit> neighbours(int64_t layer, int64_t index, int64_t k) const;
    // The k neurons whose semantic embeddings are nearest to a word's token embedding ("which
    // neurons promote `lift`?"). Throws Error when the vocabulary lacks the word.
    std::vector<NeuronHit> token_search(const std::string& word, int64_t k) const;
    // Matches an ad-hoc concept over the whole cache with the workspace's search and returns the
    // candidates, as `interp match --tokens` would write them.
    Candidates match(const std::string& name, const std::vector<std::string>& words, const MatchParams& params) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace interp::ui
