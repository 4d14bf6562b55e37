// The LLaMA forward pass interp steers, as transformers' LlamaForCausalLM computes it: token
// embedding, RMSNorm, rotary embeddings (rotate_half pairing, or adjacent pairs for a GGUF;
// rope_scaling linear, dynamic NTK or llama3, or a GGUF's rope_freqs factors), multi-head / grouped-query attention with a KV cache, gated FFN (hidden_act silu, gelu,
// gelu_pytorch_tanh or relu), the optional attention and MLP biases, final norm, lm_head, computed
// in f32 from weights read straight out of the memory map (F32, F16 or BF16). A checkpoint with
// any other forward-pass field or tensor (Checkpoint::forward_refusal) is refused when the Engine
// is made. The read-only model (Engine) is kept apart from everything a run changes
// (EngineState: KV cache, position, hook, recordings), as MuJoCo keeps mjModel from mjData.
//
// The FFN hook sits at the input of down_proj, m = act(gate + b_gate) * (up + b_up) (the biases
// only where mlp_bias is set; down_proj's own bias is added after it), and acts on chosen
// (layer, neuron) pairs at every position of every forward pass: replace (m_i = alpha_i, Haon et
// al.'s intervention), add (m_i += alpha_i) or scale (m_i *= alpha_i); with `record`, the
// pre-intervention m_i at the last position are kept (the RL controller's state).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "src/model/checkpoint.h"
#include "src/model/neuron-id.h"

namespace interp::model {

enum class HookMode { none, replace, add, scale };

// Made by ffn_hook_make (model/ffn-hook.h).
struct FfnHook {
    HookMode mode = HookMode::none;
    std::vector<NeuronId> neurons;  // the set, in its order
    std::vector<float> alpha;       // one per neuron of the set; change freely between calls
    bool record = false;                   // keep the set's pre-intervention activations
};

// How a product over many positions multiplies activations by BF16 weights. f32: each product as
// exact as sgemm's (the weights converted to f32), the default, which the parity tests hold to
// 1e-4 of a float64 reference. bf16: the activations rounded to bf16 and multiplied by the BF16
// kernel (AVX512-BF16), as the checkpoint's own bf16 arithmetic does on a GPU: about twice the
// rate, each product to about 2^-9 relative. Decoding (a few positions, memory-bound) and weights
// of other dtypes stay f32.
enum class Activations { f32, bf16 };
const char* activations_name(Activations a);                       // "f32", "bf16"
std::optional<Activations> activations_from_name(std::string_view s);  // nullopt when unknown
// Throws Error, one line naming `dir`, when `a` is bf16 and this CPU lacks AVX512-BF16 or the
// model's weights (its lm_head) are not BF16.
void check_activations(Activations a, const Checkpoint& ck);

// Everything one sequence's run changes.
struct EngineState {
    int64_t position = 0;                      // positions (tokens or input embeddings) consumed so far
    std::vector<std::vector<float>> keys, values;  // per layer, [max_positions, n_kv_heads * head_dim]
    FfnHook hook;
    std::vector<float> recorded;               // per neuron of the set, at the last position of the last call
    // With record_all: every layer's pre-hook m at every position since position 0, [positions, d_ff]
    // per layer (what `forward --image --record` writes; L × positions × d_ff floats).
    bool record_all = false;
    std::vector<std::vector<float>> activations;
    // With record_residual: the residual stream entering the final norm at every new position of
    // the last call, [T, d_model] (what direct logit attribution divides by its RMS).
    bool record_residual = false;
    std::vector<float> residual;
    // The buffer a call's activations are carved from, kept between calls: a step of a small model
    // would otherwise spend much of its time faulting fresh pages in.
    std::vector<float> scratch;
};

class Engine {
public:
    // `threads` 0: every core. Throws Error, with the checkpoint's forward_refusal line, for a
    // model the forward pass does not compute.
    // `activations`: how prompts multiply BF16 weights (check_activations refuses what cannot run).
    explicit Engine(const Checkpoint& ck, int threads = 0, Activations activations = Activations::f32);

    const Checkpoint& checkpoint() const { return ck_; }
    EngineState new_state() const;

    // The input embeddings of `ids`: their embed_tokens rows as f32, [ids.size(), d_model]
    // row-major, the rows a caller assembles with its own vectors (OpenVLA's projected image
    // patches after BOS) for forward_embeddings. Throws Error for ids outside the vocabulary.
    std::vector<float> embed(const std::vector<int64_t>& ids) const;

    // Runs T new positions, given as input embeddings ([T, d_model] row-major: transformers'
    // inputs_embeds), through the model after what `state` holds, appending to its KV cache, and
    // returns the logits of every new position ([T, vocab rows] row-major), or of the last one
    // only when `all_logits` is false. The hook acts on every new position. Throws Error for
    // input that is not whole rows of d_model, a sequence past max_position_embeddings (unless
    // rope_scaling is dynamic, whose frequencies follow the length each call reaches, as in
    // transformers: keys already cached keep their rotation), or a hook naming neurons the model
    // does not have. A state starts a new sequence with `position = 0`, reusing its cache memory.
    std::vector<float> forward_embeddings(EngineState& state, std::span<const float> embeddings,
                                          bool all_logits = true) const;

    // forward_embeddings of embed(ids).
    std::vector<float> forward(EngineState& state, const std::vector<int64_t>& ids, bool all_logits = true) const;

private:
    void check_call(const EngineState& state, int64_t T) const;

    const Checkpoint& ck_;
    int threads_;
    Activations activations_;
};

// Rotary frequencies inv_freq[i] (head_dim / 2 of them) for a call that reaches `positions`
// positions, as transformers' modeling_rope_utils computes them (in double here), then divided by
// a GGUF's rope_freq_factors. Dynamic NTK raises the base once the sequence passes
// max_position_embeddings, and transformers recomputes it on every call that does: keys already
// cached keep the rotation they were given.
std::vector<double> rope_frequencies(const LlamaConfig& c, int64_t positions);

// y[t][o] = sum_i x[t][i] * W[o][i] for a weight view W (out x in) in any float dtype: a blocked
// conversion and sgemm for many rows (or, for BF16 weights with Activations::bf16, x rounded to
// bf16 and the BF16 kernel), a bandwidth-bound matrix-vector product for few. The same bits on
// any number of threads.
void linear(const WeightView& W, const float* x, int64_t T, float* y, int threads, Activations activations = Activations::f32);

}  // namespace interp::model
