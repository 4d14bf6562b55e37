// The LLaMA part of a Hugging Face config.json: either a plain LLaMA config
// ("model_type": "llama") or an OpenVLA config whose LLaMA backbone sits under "text_config".
// Fields that config.json leaves out take the defaults of transformers' LlamaConfig (OpenVLA's
// text_config relies on them: it names little more than vocab_size), and are listed in
// `defaulted` so that `interp inspect` can say so.
//
// The fields that change the forward pass's arithmetic are honoured where transformers'
// LlamaForCausalLM computes them and interp does too (rope_scaling of type linear, dynamic and
// llama3, attention_bias, mlp_bias, hidden_act silu / gelu / gelu_pytorch_tanh / relu, head_dim);
// any other value is not an error of the file — the projection never reads those fields — but is
// kept as `forward_refusal`, one line naming the file, the field and its value, which everything
// that runs the forward pass (model/engine.h) refuses.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace interp::model {

// The FFN activation of hidden_act: m = act(gate) * up.
enum class Activation { silu, gelu, gelu_tanh, relu };
const char* activation_name(Activation a);  // as config.json spells it ("gelu_pytorch_tanh")

enum class RopeScalingType { none, linear, dynamic, llama3 };
const char* rope_scaling_name(RopeScalingType t);  // "none", "linear", ...

// rope_scaling (or transformers 5's rope_parameters), as transformers' modeling_rope_utils reads it.
struct RopeScaling {
    RopeScalingType type = RopeScalingType::none;
    double factor = 1.0;                  // linear, dynamic, llama3
    double low_freq_factor = 0.0;         // llama3
    double high_freq_factor = 0.0;        // llama3
    int64_t original_max_positions = 0;   // llama3: original_max_position_embeddings
};

struct LlamaConfig {
    std::string architecture;          // "LlamaForCausalLM", "OpenVLAForActionPrediction", ...
    bool nested = false;               // LLaMA fields come from "text_config" (OpenVLA layout)
    int64_t n_layers = 32;             // num_hidden_layers
    int64_t d_model = 4096;            // hidden_size
    int64_t d_ff = 11008;              // intermediate_size
    int64_t n_heads = 32;              // num_attention_heads
    int64_t n_kv_heads = 32;           // num_key_value_heads (defaults to n_heads)
    int64_t head_dim = 128;            // head_dim (defaults to d_model / n_heads)
    int64_t vocab_size = 32000;        // rows of embed_tokens and lm_head (padded for OpenVLA)
    int64_t max_positions = 2048;      // max_position_embeddings
    double rms_norm_eps = 1e-6;
    double rope_theta = 10000.0;
    bool tie_embeddings = false;       // tie_word_embeddings: lm_head is embed_tokens
    RopeScaling rope_scaling;
    Activation activation = Activation::silu;  // hidden_act
    bool attention_bias = false;       // q, k, v and o_proj carry a .bias
    bool mlp_bias = false;             // gate, up and down_proj carry a .bias
    bool rope_interleaved = false;     // q and k rows in llama.cpp's order (a GGUF checkpoint): adjacent pairs rotate
    std::vector<double> rope_freq_factors;  // a GGUF's rope_freqs.weight: frequency i is divided by factor i (llama 3)
    std::string forward_refusal;       // "" or why the forward pass must refuse this config (one line)
    std::string torch_dtype;           // as written ("bfloat16"), empty when absent
    std::vector<std::string> defaulted;  // names of the fields config.json left out
    nlohmann::json raw;                // the whole file (norm_stats, n_action_bins, ...)
};

// Reads `path` (a config.json); throws Error naming the file and field on anything invalid.
LlamaConfig config_load(const std::string& path);
LlamaConfig config_parse(const nlohmann::json& json, const std::string& path);

// The architecture-defining fields as one stable line, for fingerprints.
std::string config_canonical(const LlamaConfig& config);

}  // namespace interp::model
