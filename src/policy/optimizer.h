// AdamW (Loshchilov & Hutter: Adam's update plus weight decay applied to the weights directly,
// not through the gradient) with bias correction, weight decay on the matrices only (embeddings
// and projections; not the norms or biases, whose pull toward 0 would only fight the model),
// global gradient-norm clipping, and one whole training step of the policy network.
#pragma once

#include <cstdint>
#include <vector>

#include "src/policy/network.h"

namespace interp::policy {

struct AdamWConfig {
    double beta1 = 0.9;
    double beta2 = 0.95;  // llm.c's and most LLM recipes' choice for short runs
    double eps = 1e-8;
    double weight_decay = 0.1;  // per unit of learning rate, on matrices only
    double clip_norm = 1.0;     // global gradient-norm ceiling; 0: no clipping
};

class AdamW {
public:
    AdamW(const AdamWConfig& config, const std::vector<TensorEntry>& tensors);

    // One update of every parameter: with t the step count after it, m and v the moving averages
    // of g and g^2, p -= lr * (m / (1 - beta1^t) / (sqrt(v / (1 - beta2^t)) + eps) + wd * p),
    // the wd term on matrices only. `grads` is not modified. Every entry is updated alone, so
    // `threads` cannot change the result.
    void step(std::vector<float>& params, const std::vector<float>& grads, double lr, int threads = 1);

    const AdamWConfig& config() const { return config_; }
    int64_t steps() const { return t_; }
    const std::vector<float>& first_moment() const { return m_; }
    const std::vector<float>& second_moment() const { return v_; }

private:
    AdamWConfig config_;
    std::vector<TensorEntry> tensors_;
    std::vector<float> m_, v_;
    int64_t t_ = 0;
};

// sqrt(sum g^2), summed in double in index order.
double gradient_norm(const std::vector<float>& grads);

// Scales grads so that their norm is at most max_norm (nothing when max_norm is 0); returns the
// norm before clipping.
double clip_gradients(std::vector<float>& grads, double max_norm);

struct StepResult {
    double loss = 0;
    double grad_norm = 0;  // before clipping
};

// zero gradients, forward, backward, clip, AdamW update.
StepResult train_step(Network<float>& network, AdamW& optimizer, const Batch& batch, double lr, int threads = 1);

}  // namespace interp::policy
