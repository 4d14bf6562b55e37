// Training the embedded VLA from nothing: a SentencePiece vocabulary trained here (the suites'
// instructions, every action phrase, a little English), the expert's noise-injected
// demonstrations (vla/demos.h), then behaviour cloning of the policy network (policy/network.h):
// soft-label cross-entropy on the phrase's words (vla/grammar.h) plus a language-modelling loss on
// the instruction, AdamW with warm-up and cosine decay, and a Hugging Face folder at the end
// (policy/network-file.h) that every interp command reads. Deterministic for a seed and for any
// thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "src/policy/network.h"
#include "src/policy/optimizer.h"
#include "src/vla/demos.h"

namespace interp::vla {

struct TrainParams {
    policy::NetworkConfig network;  // vocab, n_prefix, obs_dim and max_positions are filled in
    DemoParams demos;
    int64_t vocab_size = 512;
    int64_t steps = 5000;
    int64_t batch = 64;        // step samples per optimiser step
    double lr = 2e-3;          // peak; linear warm-up, then cosine down to lr * lr_floor
    double lr_floor = 0.05;
    int64_t warmup = 200;
    double lm_weight = 0.1;    // loss weight of an instruction token against one phrase word's
    double embedding_std = 0.02;  // initial std of embed_tokens (policy::Network::init)
    // Co-training on sentences about motion (RT-2 co-trains on web text): this share of every
    // batch, each piece a language-modelling target of this weight; 0: none.
    double text_fraction = 0.0;
    double text_weight = 0.3;
    policy::AdamWConfig adamw;
    uint64_t seed = 1000;      // initialisation and batch order
    int threads = 1;
};

struct TrainProgress {
    enum class Stage { vocabulary, demonstrations, training, saving } stage = Stage::vocabulary;
    int64_t done = 0, total = 0;  // episodes (demonstrations) or optimiser steps (training)
    double loss = 0;              // mean over the steps since the last report (training)
    double grad_norm = 0;
    double samples_per_second = 0;
};
using TrainObserver = std::function<void(const TrainProgress&)>;

struct TrainSummary {
    int64_t samples = 0, episodes = 0, kept = 0, parameters = 0, vocab = 0;
    double final_loss = 0;  // mean over the last 100 steps
    double seconds = 0;
};

// The standard shape of models/minivla: LLaMA with 4 layers, d_model 128, 4 heads, d_ff 512.
policy::NetworkConfig minivla_shape();

// Trains and writes the policy folder `out` atomically (replacing it when `replace`). Throws
// Error for parameters that cannot train (no steps, a batch of 0) and whatever the parts throw.
TrainSummary train_policy(const TrainParams& params, const std::string& out, bool replace,
                          const TrainObserver& observe = {});

}  // namespace interp::vla
