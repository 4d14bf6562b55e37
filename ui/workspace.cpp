#include "ui/workspace.h"

#include "interp/projection.h"
#include "src/core/error.h"

namespace interp::ui {

struct Workspace::Impl {
    model::Checkpoint ck;
    ProjectionCache cache;
    std::unique_ptr<embeddings::NeuronSearch> search;

    Impl(const std::string& model, const std::string& cache_path)
        : ck(model), cache(cache_path), search(search_open(embeddings::SearchChoice::index_if_built, cache, ck)) {}

    int64_t row(int64_t layer, int64_t i) const { return (layer - cache.layer_begin()) * cache.d_ff() + i; }

    std::vector<NeuronHit> hits(const std::vector<embeddings::Hit>& found, int64_t skip_row, int64_t k) const {
        std::vector<NeuronHit> out;
        for (const embeddings::Hit& h : found) {
            if (h.row == skip_row || static_cast<int64_t>(out.size()) == k) continue;
            out.push_back({cache.layer_begin() + h.row / cache.d_ff(), h.row % cache.d_ff(), h.score});
        }
        return out;
    }
};

Workspace::Workspace(const std::string& model_dir, const std::string& cache_path)
    : impl_(std::make_unique<Impl>(model_dir, cache_path)) {}
Workspace::~Workspace() = default;

const model::Checkpoint& Workspace::checkpoint() const { return impl_->ck; }
const ProjectionCache& Workspace::cache() const { return impl_->cache; }
std::string Workspace::search_mode() const { return impl_->search->kind(); }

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

std::vector<Workspace::PieceLogit> Workspace::bottom_tokens(int64_t layer, int64_t index, int k) const {
    std::vector<PieceLogit> out;
    if (!in_cache(layer, index)) return out;
    for (const auto& [id, logit] : interp::bottom_tokens(impl_->ck, layer, index, k, impl_->cache.options()))
        out.push_back({id, impl_->ck.tokenizer().piece(id), logit});
    return out;
}

std::vector<NeuronHit> Workspace::neighbours(int64_t layer, int64_t index, int64_t k) const {
    if (!in_cache(layer, index)) return {};
    const Impl& w = *impl_;
    const int64_t r = w.row(layer, index);
    return w.hits(w.search->nearest(embeddings::token_mixture_of_row(w.cache.mixture(), r), k + 1), r, k);
}

std::vector<NeuronHit> Workspace::token_search(const std::string& word, int64_t k) const {
    const Impl& w = *impl_;
    const std::vector<ConceptQuery> queries = concept_queries(concept_from_words(word), w.ck);
    return w.hits(w.search->nearest(query_mixture(queries.front()), k), -1, k);
}

Candidates Workspace::match(const std::string& name, const std::vector<std::string>& words, const MatchParams& params) const {
    Concept c;
    c.name = name.empty() ? "tokens" : name;
    c.words = words;
    c.source = "interp ui";
    if (c.words.empty()) fail("match: give at least one token");
    return candidates_of(match_concept(impl_->cache, impl_->ck, *impl_->search, c, params), impl_->ck, impl_->cache);
}

}  // namespace interp::ui
