#include "interp/attribution.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"
#include "src/core/stats.h"
#include "src/model/ffn-hook.h"

namespace interp {

namespace {

// The logit of `token` from a forward pass of `prefix` (the inputs through the position) under `hook`.
double logit_at(const model::Engine& engine, std::span<const float> prefix, int64_t token, const model::FfnHook& hook) {
    model::EngineState state = engine.new_state();
    state.hook = hook;
    return engine.forward_embeddings(state, prefix, false).at(token);
}

// `hook` with neuron n zeroed as well (replace mode: a neuron of the hook gets alpha 0).
model::FfnHook zeroing(const model::FfnHook& hook, const model::NeuronId& n) {
    model::FfnHook out = hook;
    out.mode = model::HookMode::replace;
    out.record = false;
    for (size_t k = 0; k < out.neurons.size(); ++k)
        if (out.neurons[k] == n) return out.alpha[k] = 0, out;
    out.neurons.push_back(n);
    out.alpha.push_back(0);
    return out;
}

}  // namespace

Attribution attribute_tokens(const model::Engine& engine, const std::vector<int64_t>& ids, int64_t position, int64_t token,
                             const model::FfnHook& hook, const AttributionParams& params) {
    if (ids.empty()) fail("attribute: no tokens");
    return attribute_inputs(engine, engine.embed(ids), position, token, hook, params);
}

Attribution attribute_inputs(const model::Engine& engine, std::span<const float> inputs, int64_t position, int64_t token,
                             const model::FfnHook& hook, const AttributionParams& params) {
    const model::Checkpoint& ck = engine.checkpoint();
    const model::LlamaConfig& c = ck.config();
    const int64_t V = ck.lm_head().rows(), d = c.d_model, f = c.d_ff;
    const int64_t T = static_cast<int64_t>(inputs.size()) / d;
    if (position < 0 || position >= T) fail("attribute: position ", position, " is past the input's ", T, " positions (0-", T - 1, ")");
    if (hook.mode == model::HookMode::add || hook.mode == model::HookMode::scale)
        fail("attribute: a hook in ", model::hook_mode_name(hook.mode), " mode cannot also zero a neuron; use replace");
    if (token >= V) fail("attribute: token id ", token, " outside the vocabulary [0, ", V, ")");

    // One pass up to the position, recording every activation and the residual entering the norm.
    model::EngineState state = engine.new_state();
    state.hook = hook;
    state.hook.record = false;
    state.record_all = true;
    state.record_residual = true;
    const std::span<const float> prefix = inputs.first((position + 1) * d);
    const std::vector<float> logits = engine.forward_embeddings(state, prefix, false);
    Attribution out;
    out.position = position;
    out.token = token >= 0 ? token : std::max_element(logits.begin(), logits.end()) - logits.begin();
    out.logit = logits[out.token];

    // s, and u = s · (W_U[t] ⊙ g): the logit per unit of residual along each dimension.
    const float* x = state.residual.data() + position * d;
    double mean_square = 0;
    for (int64_t i = 0; i < d; ++i) mean_square += double(x[i]) * x[i];
    out.norm_scale = 1.0 / std::sqrt(mean_square / d + c.rms_norm_eps);
    std::vector<float> unembed(d), gain(d);
    ck.lm_head().row_to_f32(out.token, unembed.data());
    ck.final_norm().column_to_f32(0, gain.data());
    std::vector<double> u(d);
    for (int64_t i = 0; i < d; ++i) u[i] = out.norm_scale * double(unembed[i]) * gain[i];

    // Per layer, w = down_proj^T u (the logit per unit of each neuron), times the activation the
    // neuron actually wrote (after the hook).
    std::vector<NeuronContribution> all;
    all.reserve(c.n_layers * f);
    std::vector<float> row(f);
    out.layer_sums.assign(c.n_layers, 0.0);
    for (int64_t l = 0; l < c.n_layers; ++l) {
        const model::WeightView& down = ck.layer(l, model::LayerWeight::down_proj);  // [d_model, d_ff]
        std::vector<double> w(f, 0.0);
        for (int64_t r = 0; r < d; ++r) {
            down.row_to_f32(r, row.data());
            for (int64_t i = 0; i < f; ++i) w[i] += u[r] * row[i];
        }
        std::vector<float> m(state.activations[l].begin() + position * f, state.activations[l].begin() + (position + 1) * f);
        for (size_t k = 0; k < hook.neurons.size(); ++k)
            if (hook.mode == model::HookMode::replace && hook.neurons[k].layer == l) m[hook.neurons[k].index] = hook.alpha[k];
        for (int64_t i = 0; i < f; ++i) {
            NeuronContribution n{{l, i}, m[i], w[i], double(m[i]) * w[i], false, 0};
            out.layer_sums[l] += n.contribution;
            all.push_back(n);
        }
        out.ffn_total += out.layer_sums[l];
    }

    // The strongest at each end; ties broken by the neuron's identity, so the order is fixed.
    const size_t k = std::min<size_t>(params.top, all.size());
    auto by_contribution = [](const NeuronContribution& a, const NeuronContribution& b) {
        return a.contribution != b.contribution ? a.contribution > b.contribution : a.id < b.id;
    };
    std::vector<NeuronContribution> sorted = all;
    std::partial_sort(sorted.begin(), sorted.begin() + k, sorted.end(), by_contribution);
    out.promoters.assign(sorted.begin(), sorted.begin() + k);
    std::partial_sort(sorted.begin(), sorted.begin() + k, sorted.end(),
                      [&](const NeuronContribution& a, const NeuronContribution& b) { return by_contribution(b, a); });
    out.suppressors.assign(sorted.begin(), sorted.begin() + k);

    // Zero the strongest of both lists by |contribution| (a neuron in both, when the model has
    // fewer than 2 · top, once) and measure the logit's change.
    std::vector<NeuronContribution> chosen = out.promoters;
    for (const NeuronContribution& n : out.suppressors)
        if (std::none_of(chosen.begin(), chosen.end(), [&](const NeuronContribution& o) { return o.id == n.id; })) chosen.push_back(n);
    std::stable_sort(chosen.begin(), chosen.end(), [](const NeuronContribution& a, const NeuronContribution& b) {
        return std::abs(a.contribution) > std::abs(b.contribution);
    });
    chosen.resize(std::min<size_t>(chosen.size(), std::max<int64_t>(params.ablate, 0)));
    std::vector<double> estimate, measured;
    int64_t agree = 0;
    for (NeuronContribution& n : chosen) {
        n.ablation = logit_at(engine, prefix, out.token, zeroing(hook, n.id)) - out.logit;
        estimate.push_back(-n.contribution);
        measured.push_back(n.ablation);
        agree += (n.ablation > 0) == (-n.contribution > 0);
        for (auto* list : {&out.promoters, &out.suppressors})
            for (NeuronContribution& entry : *list)
                if (entry.id == n.id) entry.ablated = true, entry.ablation = n.ablation;
    }
    out.ablated = static_cast<int64_t>(estimate.size());
    if (out.ablated > 0) {
        out.sign_agreement = double(agree) / out.ablated;
        out.rank_correlation = spearman(estimate, measured);
    }
    return out;
}

}  // namespace interp
