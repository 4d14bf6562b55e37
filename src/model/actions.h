// OpenVLA's action tokenizer and the decoders a policy uses to read actions out of logits.
// Each action dimension in [-1, 1] is cut into 256 bins by linspace(-1, 1, 256) edges; the token
// for a value is V - digitize(value) with V the unpadded vocabulary (32000 for OpenVLA), so the
// 256 action tokens are the last ids of the tokenizer, [V - 256, V). Decoding maps a token to the
// centre of bin clip(V - token - 1, 0, 254) and un-normalises with the dataset's q01/q99 where the
// mask is true (OpenVLA leaves the gripper dimension as it is).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/model/checkpoint.h"

namespace interp::model {

struct ActionStats {
    std::vector<double> q01, q99;
    std::vector<bool> mask;
};

class ActionTokenizer {
public:
    // `vocab`: the unpadded vocabulary size; `bins`: 256 for OpenVLA.
    explicit ActionTokenizer(int64_t vocab, int bins = 256);
    // From a checkpoint: the tokenizer's piece count (or config.json's pad_token_id) as V.
    static ActionTokenizer for_checkpoint(const Checkpoint& ck);

    int64_t token_of(double value) const;      // value clipped to [-1, 1]
    double value_of(int64_t token) const;      // the bin centre, in [-1, 1]
    int64_t bin_of(int64_t token) const;       // clip(V - token - 1, 0, bins - 2): the centre value_of reads
    int64_t first_token() const { return vocab_ - bins_; }  // action tokens are [first_token, vocab)
    int bins() const { return bins_; }

private:
    int64_t vocab_;
    int bins_;
    std::vector<double> edges_, centres_;
};

// norm_stats[dataset]["action"] from config.json; `dataset` may be empty when there is only one.
// Throws Error naming config.json and the missing key.
ActionStats action_stats(const Checkpoint& ck, const std::string& dataset);

// a' = 0.5 (a + 1) (q99 - q01) + q01 where the mask is true, a elsewhere.
std::vector<double> unnormalize_action(const std::vector<double>& normalized, const ActionStats& stats);

// The highest-logit token among `tokens`.
int64_t decode_greedy(const float* logits, const std::vector<int64_t>& tokens);
// sum_i softmax(logits[tokens])_i * values[i]: the probability-weighted value over a token set.
double decode_expected(const float* logits, const std::vector<int64_t>& tokens, const std::vector<double>& values);

}  // namespace interp::model
