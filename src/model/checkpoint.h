// A LLaMA-family checkpoint in Hugging Face layout, opened read-only: config.json, one
// model.safetensors or the shards named by model.safetensors.index.json, and tokenizer.model —
// or one GGUF file (llama.cpp's; model/gguf-model.h), whose tensors are viewed under their
// Hugging Face names and shapes, quantised ones (Q8_0, Q4_K, Q6_K) dequantised as they are read.
// Opening validates everything the pipeline relies on — every tensor present, float dtype, the
// shape config.json implies — so later stages can index weights without checks of their own.
// Weights stay memory-mapped; a WeightView is a pointer into a mapping plus its dtype and shape.
//
// A checkpoint the forward pass would compute wrongly — a config value it does not compute (see
// model/config.h), or a tensor of the LLaMA part it would leave out, such as a bias whose config
// flag is off — still opens, for the readers of the projection weights, and carries the reason
// in forward_refusal(); the engine (model/engine.h) refuses it.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "src/core/dtype.h"
#include "src/model/config.h"
#include "src/model/tokenizer.h"

namespace interp::model {

// The tensors of a LLaMA layer, in Hugging Face naming order.
enum class LayerWeight { attn_norm, q_proj, k_proj, v_proj, o_proj, ffn_norm, gate_proj, up_proj, down_proj };

struct WeightView {
    std::string name;   // full name in the file, prefix included
    std::string file;   // the shard holding it
    DType dtype = DType::F32;
    std::vector<int64_t> shape;
    const uint8_t* data = nullptr;

    int64_t rows() const { return shape.empty() ? 0 : shape[0]; }
    int64_t cols() const { return shape.size() < 2 ? 1 : shape[1]; }
    uint64_t numel() const;
    // Converts row r (cols() elements) to f32.
    void row_to_f32(int64_t r, float* out) const;
    // Converts column c of a 2-D weight (rows() elements, strided) to f32.
    void column_to_f32(int64_t c, float* out) const;
    // Lets the pages of this weight leave the resident set (see release_pages).
    void release() const;
};

struct ShardInfo {
    std::string path;
    uint64_t bytes = 0;
    int tensors = 0;
};

class Checkpoint {
public:
    // Opens the checkpoint in `dir`; throws Error with one line naming the file and tensor at fault.
    explicit Checkpoint(const std::string& dir);
    ~Checkpoint();
    Checkpoint(Checkpoint&&) noexcept;
    Checkpoint& operator=(Checkpoint&&) noexcept;

    const std::string& dir() const;
    const LlamaConfig& config() const;
    const Tokenizer& tokenizer() const;
    const std::string& prefix() const;  // "" or "language_model." (OpenVLA)
    const std::vector<ShardInfo>& shards() const;
    bool sharded() const;  // read through model.safetensors.index.json
    bool gguf() const;     // opened from a .gguf file
    // The fingerprint of the checkpoint a GGUF was converted from (interp.source_fingerprint), "" if
    // none is recorded: a neuron set made on that checkpoint applies to this one.
    const std::string& source_fingerprint() const;

    const WeightView& embed_tokens() const;
    const WeightView& lm_head() const;  // embed_tokens when the embeddings are tied
    bool lm_head_tied() const;          // no lm_head tensor: lm_head() is embed_tokens()
    const WeightView& final_norm() const;
    const WeightView& layer(int64_t l, LayerWeight w) const;
    // The .bias of a projection (attention_bias: q, k, v, o_proj; mlp_bias: gate, up, down_proj),
    // or nullptr when the model has none.
    const WeightView* layer_bias(int64_t l, LayerWeight w) const;

    // "" when the forward pass computes this model as transformers' LlamaForCausalLM does, else
    // one line naming the file, the field or tensor, and its value.
    const std::string& forward_refusal() const;

    // Every LLaMA weight the pipeline reads, biases included, once each (lm_head left out when tied).
    std::vector<const WeightView*> weights() const;

    DType dtype() const;                  // of the LLaMA weights, when they share one
    bool mixed_dtypes() const;
    uint64_t parameter_count() const;     // LLaMA weights (lm_head counted once when tied)
    uint64_t weight_bytes() const;
    int64_t other_tensors() const;        // tensors outside the LLaMA part (OpenVLA's vision tower)
    // The names of the tensors outside the LLaMA part, sorted, and one of them by its full name
    // (nullopt when the checkpoint has none of that name).
    std::vector<std::string> other_tensor_names() const;
    std::optional<WeightView> other_tensor(const std::string& name) const;
    int64_t required_tensors() const;     // tensors the pipeline reads and checked

    // "xxh3:0123456789abcdef": hash of the architecture, every LLaMA tensor's name (without
    // prefix), dtype and shape, and three 4 KiB samples of its bytes. Independent of sharding and
    // of the prefix; distinguishes fine-tunes of one architecture without reading whole files.
    const std::string& fingerprint() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

const char* layer_weight_name(LayerWeight w);  // "mlp.down_proj"

}  // namespace interp::model
