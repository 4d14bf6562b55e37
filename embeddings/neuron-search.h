// One question, "which neurons are nearest to this token mixture by cosine?", behind one
// interface, as hnswlib keeps brute force and HNSW behind one: exact search over every row (the
// reference answer) and the hnswlib index (embeddings/neuron-index.h). The caller picks one when
// it opens the cache and holds it; everything that searches asks that one object.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "embeddings/mixture-search.h"

namespace interp::embeddings {

class NeuronIndex;

class NeuronSearch {
public:
    virtual ~NeuronSearch() = default;
    // The k rows nearest to q by cosine, best first, each with its exact cosine.
    virtual std::vector<Hit> nearest(const TokenMixture& q, int64_t k) const = 0;
    // "exact" or "index": how the answers are found (recorded in candidates files, shown in the ui).
    virtual const char* kind() const = 0;
};

// Exact search over every row of `m` (which must outlive the search).
std::unique_ptr<NeuronSearch> exact_neuron_search(const MixtureRows& m, const TokenEmbeddings& e, int threads);
// The index's answers over `m` (the rows it was built on): the `graph_candidates` nearest in
// sketch space and the posting lists, scored exactly. Several searches may share one index.
std::unique_ptr<NeuronSearch> index_neuron_search(std::shared_ptr<const NeuronIndex> index, const MixtureRows& m,
                                                  int64_t graph_candidates = 64);

enum class SearchChoice {
    exact,           // always exact
    index_if_built,  // the index when one was built for these rows, else exact (with a warning if it is unusable)
    index,           // the index; Error when there is none or it is stale
};

// Opens the search: the index saved at `index_prefix` (PREFIX.json, .hnsw, .tokens.safetensors)
// for the rows `identity` names, or exact search, as `choice` says.
std::unique_ptr<NeuronSearch> neuron_search_open(SearchChoice choice, const MixtureRows& m, const TokenEmbeddings& e,
                                                 const std::string& index_prefix, const std::string& identity, int threads);

}  // namespace interp::embeddings
