// A one-layer LLaMA checkpoint of a few hundred bytes (d_model 4, d_ff 8, 2 heads, 1 key/value
// head, 8 vocabulary rows, F32, no tokenizer) for the model-loading fuzz targets: what the fuzzed
// config.json or shard index is checked against. Written once per process with core's writer.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "fuzz-files.h"
#include "src/core/safetensors.h"

namespace fuzz {

inline constexpr const char* kTinyConfig =
    R"({"architectures": ["LlamaForCausalLM"], "model_type": "llama", "num_hidden_layers": 1, "hidden_size": 4,)"
    R"( "intermediate_size": 8, "num_attention_heads": 2, "num_key_value_heads": 1, "vocab_size": 8})";

struct TinyTensor {
    std::string name;
    std::vector<int64_t> shape;
};

inline std::vector<TinyTensor> tiny_tensors() {
    const std::string l = "model.layers.0.";
    return {{"model.embed_tokens.weight", {8, 4}}, {"model.norm.weight", {4}}, {"lm_head.weight", {8, 4}},
            {l + "input_layernorm.weight", {4}},   {l + "self_attn.q_proj.weight", {4, 4}},
            {l + "self_attn.k_proj.weight", {2, 4}}, {l + "self_attn.v_proj.weight", {2, 4}},
            {l + "self_attn.o_proj.weight", {4, 4}}, {l + "post_attention_layernorm.weight", {4}},
            {l + "mlp.gate_proj.weight", {8, 4}},  {l + "mlp.up_proj.weight", {8, 4}},
            {l + "mlp.down_proj.weight", {4, 8}}};
}

// Writes the tensors into `dir`: all in model.safetensors, or the first `split` of them in
// model-00001-of-00002.safetensors and the rest in model-00002-of-00002.safetensors.
inline void write_tiny_weights(const std::filesystem::path& dir, size_t split = 0) {
    std::filesystem::create_directories(dir);
    interp::SafetensorsWriter one, two;
    const std::vector<TinyTensor> all = tiny_tensors();
    for (size_t i = 0; i < all.size(); ++i) {
        int64_t n = 1;
        for (int64_t s : all[i].shape) n *= s;
        auto fill = [n, i](uint8_t* dst) {
            auto* f = reinterpret_cast<float*>(dst);
            for (int64_t j = 0; j < n; ++j) f[j] = 0.01f * static_cast<float>((j * 7 + i) % 13) - 0.06f;
        };
        (split == 0 || i < split ? one : two).add(all[i].name, interp::DType::F32, all[i].shape, fill);
    }
    if (split == 0) {
        one.write((dir / "model.safetensors").string());
    } else {
        one.write((dir / "model-00001-of-00002.safetensors").string());
        two.write((dir / "model-00002-of-00002.safetensors").string());
    }
}

}  // namespace fuzz
