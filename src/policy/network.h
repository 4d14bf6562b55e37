// The trainable policy network: the LLaMA the engine runs (token embedding, per layer RMSNorm,
// rotary grouped-query attention, RMSNorm, SwiGLU FFN, then a final RMSNorm and an untied
// lm_head), plus the observation projector of an embedded VLA: n_prefix continuous vectors of
// obs_dim values each, mapped by Linear-GELU-Linear to d_model embeddings that take the places
// right after BOS (the role of OpenVLA's image projector). Built from the operations of
// policy/ops.h; forward keeps every activation backward needs, as llm.c does.
//
// All parameters live in one flat buffer, tensor after tensor in the order of tensors() under
// their Hugging Face names (the projector as projector.fc1/fc2), and the gradients in a second
// buffer of the same layout, so that an optimiser, a checkpoint writer or a gradient check can
// walk them as one array or tensor by tensor.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace interp::policy {

struct NetworkConfig {
    int64_t vocab = 512;  // rows of embed_tokens and lm_head
    int64_t d_model = 128;
    int64_t n_layers = 4;
    int64_t n_heads = 4;
    int64_t n_kv_heads = 4;  // divides n_heads
    int64_t d_ff = 512;
    int64_t max_positions = 256;  // longest sequence, prefix slots included
    double rms_norm_eps = 1e-5;
    double rope_theta = 10000.0;
    int64_t n_prefix = 0;          // projected vectors after BOS; 0: tokens only, no projector
    int64_t obs_dim = 0;           // values per prefix vector
    int64_t projector_hidden = 0;  // width of the projector's hidden layer

    int64_t head_dim() const { return d_model / n_heads; }
};

// Throws Error naming the field when the shape cannot be built (sizes, head divisibility).
void network_config_check(const NetworkConfig& config);

struct TensorEntry {
    std::string name;            // Hugging Face name, e.g. "model.layers.0.mlp.down_proj.weight"
    std::vector<int64_t> shape;  // [out, in] for matrices (nn.Linear), [n] for norms and biases
    int64_t offset = 0;          // into the flat buffer, in elements
    int64_t numel = 0;
    bool matrix = false;  // 2-D: the tensors weight decay applies to
};

// The tensors of a network of this config, in the order of its flat buffer.
std::vector<TensorEntry> network_layout(const NetworkConfig& config);

// One training (or evaluation) batch: B sequences of T positions each. A sequence is BOS, then
// n_prefix slots holding -1 (filled by the projector from `observations`), then tokens; padding
// at the end needs no mask, since attention is causal and padded positions have no target.
struct Batch {
    int64_t size = 0;                 // B
    int64_t length = 0;               // T, at most max_positions
    std::vector<int64_t> tokens;      // [B*T]
    std::vector<float> observations;  // [B * n_prefix * obs_dim]
    std::vector<int64_t> targets;     // [B*T]: the next token to predict at a position, -1 for none
    std::vector<float> weights;       // [B*T] loss weight of each target; empty: all 1
    // Target distributions for some positions instead of one token (ops.h SoftTargets): position
    // r's are soft_tokens / soft_mass [soft_begin[r], soft_begin[r+1]); soft_begin has B*T + 1
    // entries, or none when no position has any. Such a position's `targets` entry is -1.
    std::vector<int64_t> soft_begin, soft_tokens;
    std::vector<float> soft_mass;
};

template <typename T>
class Network {
public:
    explicit Network(const NetworkConfig& config);  // parameters zero; throws Error for a bad config

    // Seeded initialisation: normal(0, 0.02) for matrices, the residual outputs (o_proj,
    // down_proj) scaled by 1/sqrt(2 n_layers), projector fc1 by 1/sqrt(obs_dim), normal(0,
    // embedding_std) for embed_tokens, norms 1, biases 0. The same seed gives the same bytes on
    // every machine.
    void init(uint64_t seed, double embedding_std = 0.02);

    const NetworkConfig& config() const { return config_; }
    const std::vector<TensorEntry>& tensors() const { return tensors_; }
    const TensorEntry& tensor(const std::string& name) const;  // throws Error when absent

    std::vector<T>& parameters() { return params_; }
    const std::vector<T>& parameters() const { return params_; }
    std::vector<T>& gradients() { return grads_; }
    const std::vector<T>& gradients() const { return grads_; }
    void zero_gradients();

    // Runs the batch, keeps the activations, and returns the mean (weighted) cross-entropy over
    // its targets. `threads` >= 1. Throws Error for a batch that does not fit the model.
    double forward(const Batch& batch, int threads = 1);
    // Adds d(loss)/d(parameters) of the last forward into gradients(), with loss scaled by `dloss`.
    void backward(int threads = 1, double dloss = 1.0);

    // Logits of the last forward, [B*T, vocab].
    const std::vector<T>& logits() const { return logits_; }

    // The projector alone: n observation vectors [n, obs_dim] to n embeddings [n, d_model].
    std::vector<T> project(const float* observations, int64_t n) const;

private:
    NetworkConfig config_;
    std::vector<TensorEntry> tensors_;
    std::vector<T> params_, grads_;
    std::vector<T> rope_cos_, rope_sin_;

    // Activations of the last forward (llm.c's ActivationTensors), sized for its batch.
    struct Activations;
    struct ActivationsDeleter {
        void operator()(Activations* a) const;
    };
    std::unique_ptr<Activations, ActivationsDeleter> acts_;
    std::vector<T> logits_;
};

extern template class Network<float>;
extern template class Network<double>;

}  // namespace interp::policy
