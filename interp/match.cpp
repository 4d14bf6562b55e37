#include "interp/match.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <cblas.h>

#include "src/core/error.h"
#include "src/core/threads.h"

namespace interp {

namespace {

// scores[q][w] = e(w) . q / |q| for every token w, and norms[w] = |e(w)|: one pass over the
// embedding matrix, converted to f32 a block of rows at a time.
void token_scores(const model::WeightView& embed, const std::vector<ConceptQuery>& queries, int threads,
                  std::vector<std::vector<float>>& scores, std::vector<float>& norms) {
    const int64_t V = embed.rows(), d = embed.cols(), Q = static_cast<int64_t>(queries.size());
    std::vector<float> unit(Q * d);
    for (int64_t q = 0; q < Q; ++q) {
        double n2 = 0;
        for (float x : queries[q].embedding) n2 += double(x) * x;
        const float inv = n2 > 0 ? static_cast<float>(1.0 / std::sqrt(n2)) : 0.0f;
        for (int64_t j = 0; j < d; ++j) unit[q * d + j] = queries[q].embedding[j] * inv;
    }
    scores.assign(Q, std::vector<float>(V));
    norms.assign(V, 0.0f);
    openblas_set_num_threads(1);  // parallel over blocks instead
    parallel_for(V, 1024, threads, [&](int64_t b, int64_t e) {
        std::vector<float> rows((e - b) * d), out((e - b) * Q);
        convert_to_f32(embed.dtype, embed.data + dtype_bytes(embed.dtype, b * d), rows.data(), (e - b) * d);
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(e - b), static_cast<int>(Q),
                    static_cast<int>(d), 1.0f, rows.data(), static_cast<int>(d), unit.data(), static_cast<int>(d), 0.0f,
                    out.data(), static_cast<int>(Q));
        for (int64_t w = b; w < e; ++w) {
            double n2 = 0;
            for (int64_t j = 0; j < d; ++j) n2 += double(rows[(w - b) * d + j]) * rows[(w - b) * d + j];
            norms[w] = static_cast<float>(std::sqrt(n2));
            for (int64_t q = 0; q < Q; ++q) scores[q][w] = out[(w - b) * Q + q];
        }
    });
    openblas_set_num_threads(threads);
}

// The key of a query in a candidate's cosines: its piece when it is one, else the word.
std::string query_key(const ConceptQuery& q) { return q.pieces.size() == 1 ? q.pieces[0] : q.word; }

}  // namespace

std::unique_ptr<embeddings::NeuronSearch> search_open(embeddings::SearchChoice choice, const ProjectionCache& cache,
                                                      const model::Checkpoint& ck, int threads) {
    cache.check_model(ck);
    return embeddings::neuron_search_open(choice, cache.mixture(), token_embeddings(ck), cache.path() + ".index", cache.identity(),
                              thread_count(threads));
}

namespace {

// The cache rows nearest to any query, k per query, in row order.
std::vector<int64_t> nearest_rows(const embeddings::NeuronSearch& search, const std::vector<ConceptQuery>& queries, int64_t k) {
    std::map<int64_t, bool> chosen;
    for (const auto& q : queries)
        for (const embeddings::Hit& h : search.nearest(query_mixture(q), k)) chosen[h.row] = true;
    std::vector<int64_t> rows;
    for (const auto& [row, unused] : chosen) rows.push_back(row);
    return rows;
}

// Token scores of every query and the norms of every token embedding (see token_scores).
struct QueryScores {
    std::vector<std::vector<float>> scores;
    std::vector<float> norms;
};

// The candidate's exact cosine to every query (by query key) and the query it is nearest to.
void score_against_queries(Neuron& c, int64_t row, const embeddings::MixtureRows& rows, const QueryScores& s,
                           const std::vector<ConceptQuery>& queries) {
    const int64_t Q = static_cast<int64_t>(queries.size());
    std::vector<float> cosines(Q);
    int64_t best = 0;
    for (int64_t q = 0; q < Q; ++q) {
        double dot = 0;
        for (int64_t j = 0; j < rows.k; ++j) dot += double(rows.probs[row * rows.k + j]) * s.scores[q][rows.ids[row * rows.k + j]];
        cosines[q] = rows.norms[row] > 0 ? static_cast<float>(dot / rows.norms[row]) : 0.0f;
        if (cosines[q] > cosines[best]) best = q;
    }
    for (int64_t q = 0; q < Q; ++q) {  // case variants of a word may share a key: the last one counts
        const std::string key = query_key(queries[q]);
        auto it = std::find_if(c.cosines.begin(), c.cosines.end(), [&](const auto& kv) { return kv.first == key; });
        if (it == c.cosines.end()) c.cosines.emplace_back(key, cosines[q]);
        else it->second = cosines[q];
    }
    c.matched_token = queries[best].word;
    c.cosine = cosines[best];
}

// The candidate's top tokens, each marked when it is close to a query, and the purity they give.
// A split query's own pieces do not count for it: the mean of ▁ r a p id lies near each of its
// fragments, and a neuron that writes "p" is not about "rapid".
void read_top_tokens(Neuron& c, int64_t row, const ProjectionCache& cache, const model::Tokenizer& tok, const QueryScores& s,
                     const std::vector<ConceptQuery>& queries, float token_cosine) {
    double on = 0, all = 0;
    for (int64_t j = 0; j < cache.k(); ++j) {
        TopToken t;
        t.id = cache.topk_id(row, j);
        t.prob = cache.topk_prob(row, j);
        t.piece = tok.piece(t.id);
        for (size_t q = 0; q < s.scores.size(); ++q) {
            const bool fragment = queries[q].split && std::find(queries[q].ids.begin(), queries[q].ids.end(), t.id) != queries[q].ids.end();
            t.on_concept = t.on_concept || (!fragment && s.norms[t.id] > 0 && s.scores[q][t.id] / s.norms[t.id] >= token_cosine);
        }
        all += t.prob;
        if (t.on_concept) on += t.prob;
        c.top_tokens.push_back(std::move(t));
    }
    c.purity = all > 0 ? static_cast<float>(on / all) : 0.0f;
}

// Best cosine first (ties by flat index), ranks from 1.
void rank_by_cosine(std::vector<Neuron>& candidates) {
    std::sort(candidates.begin(), candidates.end(), [](const Neuron& a, const Neuron& b) {
        return a.cosine != b.cosine ? a.cosine > b.cosine : a.flat < b.flat;
    });
    for (size_t i = 0; i < candidates.size(); ++i) candidates[i].rank = static_cast<int64_t>(i) + 1;
}

}  // namespace

MatchResult match_concept(const ProjectionCache& cache, const model::Checkpoint& ck, const embeddings::NeuronSearch& search,
                          const Concept& subject, const MatchParams& params) {
    cache.check_model(ck);
    if (params.k < 1) fail("match: --k must be at least 1");
    MatchResult result;
    result.subject = subject;
    result.params = params;
    result.search = search.kind();
    result.queries = concept_queries(subject, ck);
    const std::vector<int64_t> chosen = nearest_rows(search, result.queries, params.k);

    // Every candidate's exact cosine to every query, and its tokens' closeness to the concept.
    QueryScores s;
    token_scores(ck.embed_tokens(), result.queries, thread_count(params.threads), s.scores, s.norms);
    const embeddings::MixtureRows rows = cache.mixture();
    for (const int64_t row : chosen) {
        Neuron c;
        c.layer = cache.layer_begin() + row / cache.d_ff();
        c.index = row % cache.d_ff();
        c.flat = c.layer * cache.d_ff() + c.index;
        score_against_queries(c, row, rows, s, result.queries);
        read_top_tokens(c, row, cache, ck.tokenizer(), s, result.queries, params.token_cosine);
        c.suggest_keep = c.purity >= params.keep_purity && c.cosine >= params.keep_cosine;
        result.candidates.push_back(std::move(c));
    }
    rank_by_cosine(result.candidates);
    return result;
}

ModelInfo model_info(const model::Checkpoint& ck) {
    const model::LlamaConfig& c = ck.config();
    return {ck.fingerprint(), ck.dir(), c.n_layers, c.d_model, c.d_ff, c.vocab_size, ck.source_fingerprint()};
}

Candidates candidates_of(const MatchResult& m, const model::Checkpoint& ck, const ProjectionCache& cache) {
    Candidates c;
    c.model = model_info(ck);
    c.cache = {cache.path(), cache.layer_begin(), cache.layer_end(), cache.k()};
    c.subject = m.subject;
    c.subject.case_variants = false;  // not part of the file: the queries say what was asked
    c.queries = m.queries;
    for (auto& q : c.queries) q.embedding.clear();
    c.parameters = {m.params.k, m.search, m.params.token_cosine, m.params.keep_purity, m.params.keep_cosine};
    c.neurons = m.candidates;
    return c;
}

}  // namespace interp
