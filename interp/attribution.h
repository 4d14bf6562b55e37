// Direct logit attribution of FFN neurons (interp attribute): how much each neuron's write into
// the residual stream adds, at one position, to the logit of one token.
//
// The logit of token t at position P is W_U[t] · (g ⊙ x_P) · s, with x_P the residual stream
// entering the final RMSNorm, g its weight and s = 1 / sqrt(mean(x_P²) + eps). x_P is a sum of
// parts (the embedding, every attention output, every FFN output), and neuron (l, i) writes
// m_{l,i}(P) · v_{l,i} into it, v its value vector (down_proj column). With s held at the value
// the model computed at P (the norm linearised at the actual residual, as TransformerLens's
// attribution does), the logit is linear in those parts, and neuron (l, i)'s direct contribution
// is
//     c_{l,i} = m_{l,i}(P) · s · (W_U[t] ⊙ g) · v_{l,i},
// exact as a decomposition of the logit given s. What it leaves out is the neuron's indirect
// effect (through later layers and through s): ablation measures the whole. For the strongest
// neurons the measured effect of zeroing each one (m_{l,i} = 0 at every position, one forward
// pass with the hook) is set beside the linear estimate -c_{l,i}.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "src/model/engine.h"
#include "src/model/neuron-id.h"

namespace interp {

struct NeuronContribution {
    model::NeuronId id;
    float activation = 0;     // m at P, after the hook
    double per_unit = 0;      // s · (W_U[t] ⊙ g) · v: the logit one unit of activation adds
    double contribution = 0;  // activation · per_unit
    bool ablated = false;
    double ablation = 0;      // measured logit change when the neuron is zeroed (when ablated)
};

struct AttributionParams {
    int64_t top = 20;     // neurons listed at each end: the strongest promoters and suppressors
    int64_t ablate = 10;  // of those, the promoters and suppressors (by |contribution|) zeroed and measured
};

struct Attribution {
    int64_t position = 0, token = 0;
    double logit = 0;              // of the token at the position, as the model computed it
    double norm_scale = 0;         // s
    double ffn_total = 0;          // sum of every neuron's contribution
    std::vector<double> layer_sums;             // per layer, the sum of its neurons' contributions
    std::vector<NeuronContribution> promoters;  // the largest contributions, descending
    std::vector<NeuronContribution> suppressors;  // the smallest, ascending
    // Over the ablated neurons: the share whose measured change has the sign of -contribution,
    // and Spearman's rank correlation between -contribution and the measured change.
    int64_t ablated = 0;
    double sign_agreement = 0, rank_correlation = 0;
};

// Attributes the logit of `token` (-1: the one the model ranks first) at `position` of the input
// embeddings `inputs` ([T, d_model]: token rows, or a policy step's prefix rows and words), run
// with `hook` (its mode none, or replace: an add or scale hook cannot also zero a neuron, and is
// refused). Throws Error naming what is out of range.
Attribution attribute_inputs(const model::Engine& engine, std::span<const float> inputs, int64_t position, int64_t token,
                             const model::FfnHook& hook, const AttributionParams& params);
// The same for token ids (their embed_tokens rows).
Attribution attribute_tokens(const model::Engine& engine, const std::vector<int64_t>& ids, int64_t position, int64_t token,
                             const model::FfnHook& hook, const AttributionParams& params);

}  // namespace interp
