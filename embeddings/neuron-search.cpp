#include "embeddings/neuron-search.h"

#include <filesystem>

#include "embeddings/neuron-index.h"
#include "src/core/error.h"

namespace interp::embeddings {

namespace {

class ExactSearch final : public NeuronSearch {
public:
    ExactSearch(const MixtureRows& m, const TokenEmbeddings& e, int threads) : m_(m), e_(e), threads_(threads) {}
    std::vector<Hit> nearest(const TokenMixture& q, int64_t k) const override {
        const std::vector<float> v = token_mixture_vector(e_, q);
        return exact_search(m_, e_, v.data(), k, threads_);
    }
    const char* kind() const override { return "exact"; }

private:
    MixtureRows m_;
    TokenEmbeddings e_;
    int threads_;
};

class IndexSearch final : public NeuronSearch {
public:
    IndexSearch(std::shared_ptr<const NeuronIndex> index, const MixtureRows& m, int64_t graph_candidates)
        : index_(std::move(index)), m_(m), graph_candidates_(graph_candidates) {}
    std::vector<Hit> nearest(const TokenMixture& q, int64_t k) const override { return index_->search(m_, q, k, graph_candidates_); }
    const char* kind() const override { return "index"; }

private:
    std::shared_ptr<const NeuronIndex> index_;
    MixtureRows m_;
    int64_t graph_candidates_;
};

std::shared_ptr<const NeuronIndex> loaded(const std::string& prefix, const std::string& identity) {
    return std::make_shared<const NeuronIndex>(NeuronIndex::load(prefix, identity));
}

}  // namespace

std::unique_ptr<NeuronSearch> exact_neuron_search(const MixtureRows& m, const TokenEmbeddings& e, int threads) {
    return std::make_unique<ExactSearch>(m, e, threads);
}

std::unique_ptr<NeuronSearch> index_neuron_search(std::shared_ptr<const NeuronIndex> index, const MixtureRows& m,
                                                  int64_t graph_candidates) {
    return std::make_unique<IndexSearch>(std::move(index), m, graph_candidates);
}

std::unique_ptr<NeuronSearch> neuron_search_open(SearchChoice choice, const MixtureRows& m, const TokenEmbeddings& e,
                                                 const std::string& index_prefix, const std::string& identity, int threads) {
    if (choice == SearchChoice::exact) return exact_neuron_search(m, e, threads);
    if (choice == SearchChoice::index) return index_neuron_search(loaded(index_prefix, identity), m);
    if (!std::filesystem::exists(index_prefix + ".json")) return exact_neuron_search(m, e, threads);
    try {
        return index_neuron_search(loaded(index_prefix, identity), m);
    } catch (const Error& err) {
        warn(cat(err.what(), " (using exact search)"));
        return exact_neuron_search(m, e, threads);
    }
}

}  // namespace interp::embeddings
