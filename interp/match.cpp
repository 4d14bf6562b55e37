#include "interp/match.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <cblas.h>

#include "core/error.h"
#include "core/threads.h"
#include "embeddings/mixture-search.h"

namespace interp {

namespace {

// scores[q][w] = e(w) . q / |q| for every token w, and norms[w] = |e(w)|: one pass over the
// embedding matrix, converted to f32 a block of rows at a time.
void token_scores(const WeightView& embed, const std::vector<ConceptQuery>& queries, int threads,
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
        convert_to_f32(embed.dtype, embed.data + b * d * dtype_size(embed.dtype), rows.data(), (e - b) * d);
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

}  // namespace

TokenEmbeddings token_embeddings(const Checkpoint& ck) {
    const WeightView& e = ck.embed_tokens();
    return TokenEmbeddings{e.data, e.dtype, e.rows(), e.cols()};
}

MatchResult match_concept(const ProjectionCache& cache, const Checkpoint& ck, const Concept& subject,
                          const MatchParams& params) {
    cache.check_model(ck);
    if (params.k < 1) fail("match: --k must be at least 1");
    const int threads = thread_count(params.threads);
    MatchResult result;
    result.subject = subject;
    result.params = params;
    result.queries = concept_queries(subject, ck);
    const int64_t Q = static_cast<int64_t>(result.queries.size()), N = cache.rows();

    std::vector<std::vector<float>> scores;
    std::vector<float> norms;
    token_scores(ck.embed_tokens(), result.queries, threads, scores, norms);

    const MixtureRows rows = cache.mixture();
    std::vector<std::vector<float>> cosines(Q, std::vector<float>(N));
    std::map<int64_t, bool> chosen;  // cache rows, ordered
    for (int64_t q = 0; q < Q; ++q) {
        mixture_cosines(rows, scores[q].data(), cosines[q].data(), threads);
        for (const Hit& h : top_hits(cosines[q].data(), N, params.k)) chosen[h.row] = true;
    }

    const Tokenizer& tok = ck.tokenizer();
    for (const auto& [row, unused] : chosen) {
        Candidate c;
        c.layer = cache.layer_begin() + row / cache.d_ff();
        c.index = row % cache.d_ff();
        c.flat = c.layer * cache.d_ff() + c.index;
        int64_t best = 0;
        for (int64_t q = 0; q < Q; ++q) {
            c.cosines.push_back(cosines[q][row]);
            if (cosines[q][row] > cosines[best][row]) best = q;
        }
        c.matched_word = result.queries[best].word;
        c.cosine = cosines[best][row];
        double on = 0, all = 0;
        for (int64_t j = 0; j < cache.k(); ++j) {
            TopToken t;
            t.id = cache.topk_id(row, j);
            t.prob = cache.topk_prob(row, j);
            t.piece = tok.piece(t.id);
            for (int64_t q = 0; q < Q; ++q)
                t.on_concept = t.on_concept || (norms[t.id] > 0 && scores[q][t.id] / norms[t.id] >= params.token_cosine);
            all += t.prob;
            if (t.on_concept) on += t.prob;
            c.top_tokens.push_back(std::move(t));
        }
        c.purity = all > 0 ? static_cast<float>(on / all) : 0.0f;
        c.suggest_keep = c.purity >= params.keep_purity && c.cosine >= params.keep_cosine;
        result.candidates.push_back(std::move(c));
    }
    std::sort(result.candidates.begin(), result.candidates.end(), [](const Candidate& a, const Candidate& b) {
        return a.cosine != b.cosine ? a.cosine > b.cosine : a.flat < b.flat;
    });
    return result;
}

}  // namespace interp
