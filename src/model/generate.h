// Reading what the model says next: the most likely tokens of a row of logits, and greedy
// decoding through the engine (model/engine.h), its hook acting on every generated position.
#pragma once

#include <cstdint>
#include <vector>

#include "src/model/engine.h"

namespace interp::model {

struct TokenProbability {
    int64_t id = 0;
    double probability = 0;  // softmax over the whole row
};

// The `k` highest logits of a row of `vocab` (fewer when vocab < k), most likely first, ties to
// the lower id, with their softmax probabilities over the whole row.
std::vector<TokenProbability> logits_top(const float* logits, int64_t vocab, int64_t k);

// Greedy decoding after a forward pass: `logits` is the last position's row (vocab rows long),
// `state` the state that produced it. Returns `count` tokens, each the most likely (logits_top's
// first) after the sequence so far; each is fed through the engine, so `state` ends holding the
// continuation as well.
std::vector<int64_t> generate_greedy(const Engine& engine, EngineState& state, const std::vector<float>& logits,
                                     int count);

}  // namespace interp::model
