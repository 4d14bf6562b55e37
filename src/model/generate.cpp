#include "src/model/generate.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

namespace interp::model {

std::vector<TokenProbability> logits_top(const float* logits, int64_t vocab, int64_t k) {
    k = std::min(k, vocab);
    if (k <= 0) return {};
    std::vector<int64_t> order(vocab);
    std::iota(order.begin(), order.end(), int64_t{0});
    std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int64_t a, int64_t b) {
        return logits[a] > logits[b] || (logits[a] == logits[b] && a < b);
    });
    const double max = logits[order[0]];
    double sum = 0;
    for (int64_t i = 0; i < vocab; ++i) sum += std::exp(double(logits[i]) - max);
    std::vector<TokenProbability> top(k);
    for (int64_t i = 0; i < k; ++i) top[i] = {order[i], std::exp(double(logits[order[i]]) - max) / sum};
    return top;
}

std::vector<int64_t> generate_greedy(const Engine& engine, EngineState& state, const std::vector<float>& logits,
                                     int count) {
    const int64_t vocab = engine.checkpoint().lm_head().rows();
    assert(static_cast<int64_t>(logits.size()) == vocab);
    std::vector<int64_t> tokens;
    std::vector<float> row = logits;
    for (int i = 0; i < count; ++i) {
        tokens.push_back(logits_top(row.data(), vocab, 1).front().id);
        row = engine.forward(state, {tokens.back()}, false);
    }
    return tokens;
}

}  // namespace interp::model
