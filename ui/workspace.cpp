#include "ui/workspace.h"

#include <filesystem>
#include <optional>

#include "core/error.h"
#include "embeddings/neuron-index.h"
#include "interp/neuron-set.h"

namespace interp::ui {

struct Workspace::Impl {
    Checkpoint ck;
    ProjectionCache cache;
    TokenEmbeddings e;
    MixtureRows m;
    // Loaded on first use; `tried` so that a missing or stale index is looked for once.
    mutable std::optional<NeuronIndex> index;
    mutable bool tried = false;

    Impl(const std::string& model, const std::string& cache_path) : ck(model), cache(cache_path) {
        cache.check_model(ck);
        e = token_embeddings(ck);
        m = cache.mixture();
    }

    const NeuronIndex* find_index() const {
        if (!tried) {
            tried = true;
            const std::string prefix = cache.path() + ".index";
            if (std::filesystem::exists(prefix + ".json")) {
                try {
                    index = NeuronIndex::load(prefix, cache.identity());
                } catch (const Error& err) {
                    warn(cat(err.what(), " (using exact search)"));
                }
            }
        }
        return index ? &*index : nullptr;
    }

    int64_t row(int64_t layer, int64_t i) const { return (layer - cache.layer_begin()) * cache.d_ff() + i; }

    std::vector<NeuronHit> hits(const std::vector<Hit>& found, int64_t skip_row, int64_t k) const {
        std::vector<NeuronHit> out;
        for (const Hit& h : found) {
            if (h.row == skip_row || static_cast<int64_t>(out.size()) == k) continue;
            out.push_back({cache.layer_begin() + h.row / cache.d_ff(), h.row % cache.d_ff(), h.score});
        }
        return out;
    }
};

Workspace::Workspace(const std::string& model_dir, const std::string& cache_path)
    : impl_(std::make_unique<Impl>(model_dir, cache_path)) {}
Workspace::~Workspace() = default;

const Checkpoint& Workspace::checkpoint() const { return impl_->ck; }
const ProjectionCache& Workspace::cache() const { return impl_->cache; }
std::string Workspace::search_mode() const { return impl_->find_index() ? "index" : "exact"; }

bool Workspace::in_cache(int64_t layer, int64_t index) const {
    const ProjectionCache& c = impl_->cache;
    return layer >= c.layer_begin() && layer < c.layer_end() && index >= 0 && index < c.d_ff();
}

std::vector<PieceProb> Workspace::top_tokens(int64_t layer, int64_t index) const {
    std::vector<PieceProb> out;
    if (!in_cache(layer, index)) return out;
    const int64_t r = impl_->row(layer, index);
    for (int64_t j = 0; j < impl_->cache.k(); ++j) {
        const int32_t id = impl_->cache.topk_id(r, j);
        out.push_back({id, impl_->ck.tokenizer().piece(id), impl_->cache.topk_prob(r, j)});
    }
    return out;
}

std::vector<NeuronHit> Workspace::neighbours(int64_t layer, int64_t index, int64_t k) const {
    if (!in_cache(layer, index)) return {};
    const Impl& w = *impl_;
    const int64_t r = w.row(layer, index);
    if (const NeuronIndex* idx = w.find_index()) return w.hits(idx->search(w.m, token_mixture_of_row(w.m, r), k + 1), r, k);
    std::vector<float> q(w.e.dim);
    mixture_vector(w.m, w.e, r, q.data());
    return w.hits(exact_search(w.m, w.e, q.data(), k + 1, 0), r, k);
}

std::vector<NeuronHit> Workspace::token_search(const std::string& word, int64_t k) const {
    const Impl& w = *impl_;
    const std::vector<ConceptQuery> queries = concept_queries(concept_from_words(word), w.ck);
    const ConceptQuery& q = queries.front();
    if (const NeuronIndex* idx = w.find_index()) {
        TokenMixture mix;
        for (int64_t id : q.ids) mix.ids.push_back(static_cast<int32_t>(id));
        mix.weights.assign(mix.ids.size(), 1.0f / mix.ids.size());
        return w.hits(idx->search(w.m, mix, k), -1, k);
    }
    return w.hits(exact_search(w.m, w.e, q.embedding.data(), k, 0), -1, k);
}

nlohmann::ordered_json Workspace::match(const std::string& name, const std::vector<std::string>& words,
                                        const MatchParams& params) const {
    Concept c;
    c.name = name.empty() ? "tokens" : name;
    c.words = words;
    c.source = "interp ui";
    if (c.words.empty()) fail("match: give at least one token");
    return candidates_json(match_concept(impl_->cache, impl_->ck, c, params), impl_->ck, impl_->cache);
}

}  // namespace interp::ui
