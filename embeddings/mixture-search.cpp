#include "embeddings/mixture-search.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "src/core/dot.h"
#include "src/core/error.h"
#include "src/core/threads.h"

namespace interp::embeddings {

namespace {


double norm_of(const float* q, int64_t n) {
    double q2 = 0;
    for (int64_t j = 0; j < n; ++j) q2 += double(q[j]) * q[j];
    return std::sqrt(q2);
}

}  // namespace

void mixture_cosines(const MixtureRows& m, const float* token_scores, float* out, int threads) {
    parallel_for(m.rows, 4096, threads, [&](int64_t b, int64_t e) {
        for (int64_t n = b; n < e; ++n) {
            const int32_t* ids = m.ids + n * m.k;
            const float* probs = m.probs + n * m.k;
            double dot = 0;
            for (int64_t j = 0; j < m.k; ++j) dot += double(probs[j]) * token_scores[ids[j]];
            out[n] = m.norms[n] > 0 ? static_cast<float>(dot / m.norms[n]) : 0.0f;
        }
    });
}

std::vector<Hit> top_hits(const float* scores, int64_t n, int64_t k) {
    k = std::min(k, n);
    std::vector<Hit> hits;
    hits.reserve(k + 1);
    auto better = [](const Hit& a, const Hit& b) { return a.score != b.score ? a.score > b.score : a.row < b.row; };
    for (int64_t i = 0; i < n; ++i) {
        if (static_cast<int64_t>(hits.size()) == k && !better(Hit{i, scores[i]}, hits.back())) continue;
        Hit h{i, scores[i]};
        hits.insert(std::upper_bound(hits.begin(), hits.end(), h, better), h);
        if (static_cast<int64_t>(hits.size()) > k) hits.pop_back();
    }
    return hits;
}

std::vector<Hit> rerank_exact(const MixtureRows& m, const TokenEmbeddings& e, const float* q,
                              const std::vector<int64_t>& rows, int64_t k) {
    const double q_norm = norm_of(q, e.dim);
    std::unordered_map<int32_t, float> token_score;  // e(w) . q / |q|, for the tokens met
    std::vector<float> row(e.dim);
    std::vector<float> scores(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
        const int64_t n = rows[i];
        double mixed = 0;
        for (int64_t j = 0; j < m.k; ++j) {
            const int32_t w = m.ids[n * m.k + j];
            auto it = token_score.find(w);
            if (it == token_score.end()) {
                e.row(w, row.data());
                const float s = dot_f32(row.data(), q, e.dim);
                it = token_score.emplace(w, q_norm > 0 ? static_cast<float>(s / q_norm) : 0.0f).first;
            }
            mixed += double(m.probs[n * m.k + j]) * it->second;
        }
        scores[i] = m.norms[n] > 0 ? static_cast<float>(mixed / m.norms[n]) : 0.0f;
    }
    std::vector<Hit> hits = top_hits(scores.data(), static_cast<int64_t>(scores.size()), k);
    for (auto& h : hits) h.row = rows[h.row];
    return hits;
}

std::vector<Hit> exact_search(const MixtureRows& m, const TokenEmbeddings& e, const float* q, int64_t k, int threads) {
    const double q_norm = norm_of(q, e.dim);
    std::vector<float> token_scores(e.rows), cosines(m.rows);
    parallel_for(e.rows, 1024, threads, [&](int64_t b, int64_t end) {
        std::vector<float> row(e.dim);
        for (int64_t w = b; w < end; ++w) {
            e.row(w, row.data());
            token_scores[w] = q_norm > 0 ? static_cast<float>(dot_f32(row.data(), q, e.dim) / q_norm) : 0.0f;
        }
    });
    mixture_cosines(m, token_scores.data(), cosines.data(), threads);
    return top_hits(cosines.data(), m.rows, k);
}

TokenMixture token_mixture_of_row(const MixtureRows& m, int64_t row) {
    TokenMixture q;
    q.ids.assign(m.ids + row * m.k, m.ids + (row + 1) * m.k);
    q.weights.assign(m.probs + row * m.k, m.probs + (row + 1) * m.k);
    return q;
}

std::vector<float> token_mixture_vector(const TokenEmbeddings& e, const TokenMixture& q) {
    std::vector<float> out(e.dim, 0.0f), t(e.dim);
    for (size_t j = 0; j < q.ids.size(); ++j) {
        if (q.ids[j] < 0 || q.ids[j] >= e.rows) fail("search: query token ", q.ids[j], " outside the vocabulary [0, ", e.rows, ")");
        e.row(q.ids[j], t.data());
        for (int64_t x = 0; x < e.dim; ++x) out[x] += q.weights[j] * t[x];
    }
    return out;
}

void mixture_vector(const MixtureRows& m, const TokenEmbeddings& e, int64_t row, float* out) {
    const std::vector<float> v = token_mixture_vector(e, token_mixture_of_row(m, row));
    std::copy(v.begin(), v.end(), out);
}

}  // namespace interp::embeddings
