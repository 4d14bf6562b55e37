#include "embeddings/recall.h"

#include <algorithm>
#include <chrono>
#include <random>

namespace interp::embeddings {

std::vector<TokenMixture> sample_token_queries(int64_t count, int64_t tokens, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<TokenMixture> out;
    for (int64_t i = 0; i < count; ++i)
        out.push_back({{static_cast<int32_t>(std::uniform_int_distribution<int64_t>(0, tokens - 1)(rng))}, {1.0f}});
    return out;
}

std::vector<TokenMixture> sample_row_queries(const MixtureRows& m, int64_t count, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<TokenMixture> out;
    for (int64_t i = 0; i < count; ++i) out.push_back(token_mixture_of_row(m, std::uniform_int_distribution<int64_t>(0, m.rows - 1)(rng)));
    return out;
}

Answers answers_of(const NeuronSearch& search, const std::vector<TokenMixture>& queries, int64_t k) {
    using Clock = std::chrono::steady_clock;
    Answers a;
    for (const auto& q : queries) {
        const auto start = Clock::now();
        a.hits.push_back(search.nearest(q, k));
        a.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    }
    return a;
}

Recall recall_of(const Answers& found, const Answers& reference) {
    Recall r;
    if (reference.hits.empty()) return r;
    double total = 0;
    for (size_t i = 0; i < reference.hits.size(); ++i) {
        const auto& truth = reference.hits[i];
        const auto& got = found.hits.at(i);
        int64_t same = 0;
        for (const Hit& h : truth) same += std::any_of(got.begin(), got.end(), [&](const Hit& g) { return g.row == h.row; });
        const double share = truth.empty() ? 1.0 : double(same) / double(truth.size());
        total += share;
        r.min = std::min(r.min, share);
    }
    r.mean = total / double(reference.hits.size());
    return r;
}

double percentile(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

}  // namespace interp::embeddings
