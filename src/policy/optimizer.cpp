#include "src/policy/optimizer.h"

#include <cmath>

#include "src/core/error.h"
#include "src/core/threads.h"

namespace interp::policy {

AdamW::AdamW(const AdamWConfig& config, const std::vector<TensorEntry>& tensors) : config_(config), tensors_(tensors) {
    if (!(config.beta1 >= 0 && config.beta1 < 1) || !(config.beta2 >= 0 && config.beta2 < 1))
        fail("AdamW: beta1 and beta2 must lie in [0, 1), not ", config.beta1, " and ", config.beta2);
    if (!(config.eps > 0) || !(config.weight_decay >= 0) || !(config.clip_norm >= 0))
        fail("AdamW: eps must be positive and weight_decay, clip_norm not negative");
    const int64_t n = tensors.empty() ? 0 : tensors.back().offset + tensors.back().numel;
    m_.assign(n, 0.0f);
    v_.assign(n, 0.0f);
}

void AdamW::step(std::vector<float>& params, const std::vector<float>& grads, double lr, int threads) {
    if (params.size() != m_.size() || grads.size() != m_.size())
        fail("AdamW: ", params.size(), " parameters and ", grads.size(), " gradients for an optimiser of ", m_.size());
    ++t_;
    const float b1 = static_cast<float>(config_.beta1), b2 = static_cast<float>(config_.beta2);
    const float c1 = static_cast<float>(1.0 - std::pow(config_.beta1, double(t_)));
    const float c2 = static_cast<float>(1.0 - std::pow(config_.beta2, double(t_)));
    const float rate = static_cast<float>(lr), eps = static_cast<float>(config_.eps);
    for (const auto& t : tensors_) {
        const float decay = t.matrix ? static_cast<float>(config_.weight_decay) : 0.0f;
        parallel_for(t.numel, 1 << 14, threads, [&](int64_t begin, int64_t end) {
            for (int64_t i = t.offset + begin; i < t.offset + end; ++i) {
                const float g = grads[i];
                m_[i] = b1 * m_[i] + (1.0f - b1) * g;
                v_[i] = b2 * v_[i] + (1.0f - b2) * g * g;
                const float m_hat = m_[i] / c1, v_hat = v_[i] / c2;
                params[i] -= rate * (m_hat / (std::sqrt(v_hat) + eps) + decay * params[i]);
            }
        });
    }
}

double gradient_norm(const std::vector<float>& grads) {
    double s = 0;
    for (float g : grads) s += double(g) * g;
    return std::sqrt(s);
}

double clip_gradients(std::vector<float>& grads, double max_norm) {
    const double norm = gradient_norm(grads);
    if (max_norm > 0 && norm > max_norm) {
        const float scale = static_cast<float>(max_norm / norm);
        for (float& g : grads) g *= scale;
    }
    return norm;
}

StepResult train_step(Network<float>& network, AdamW& optimizer, const Batch& batch, double lr, int threads) {
    StepResult r;
    network.zero_gradients();
    r.loss = network.forward(batch, threads);
    network.backward(threads);
    r.grad_norm = clip_gradients(network.gradients(), optimizer.config().clip_norm);
    if (!std::isfinite(r.loss) || !std::isfinite(r.grad_norm))
        fail("policy training: loss ", r.loss, ", gradient norm ", r.grad_norm, " at step ", optimizer.steps() + 1,
             " (diverged; lower the learning rate)");
    optimizer.step(network.parameters(), network.gradients(), lr, threads);
    return r;
}

}  // namespace interp::policy
