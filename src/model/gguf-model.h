// LLaMA checkpoints as GGUF files, named as llama.cpp's converter (convert_hf_to_gguf.py) and
// loader name them, both ways:
//
//   model.embed_tokens.weight → token_embd.weight       model.norm.weight → output_norm.weight
//   lm_head.weight → output.weight (absent when tied)
//   model.layers.N.input_layernorm → blk.N.attn_norm    .post_attention_layernorm → blk.N.ffn_norm
//   .self_attn.{q,k,v,o}_proj → blk.N.attn_{q,k,v,output}   .mlp.{gate,up,down}_proj → blk.N.ffn_{gate,up,down}
//
// with ne = the Hugging Face shape reversed (the same bytes), and the hyper-parameters as llama.*
// keys, the vocabulary as tokenizer.ggml.*. llama.cpp rotates adjacent pairs of a head's
// dimensions where transformers rotates i with i + head_dim/2, so its converter permutes the
// rows of q_proj and k_proj (and their biases) within each head: row h·hd + 2i + j of the GGUF is
// row h·hd + j·hd/2 + i of the checkpoint. A GGUF checkpoint keeps that order and the engine
// rotates adjacent pairs for it (LlamaConfig::rope_interleaved): the same arithmetic, no copy.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "src/core/dtype.h"
#include "src/core/gguf.h"
#include "src/model/checkpoint.h"
#include "src/model/config.h"
#include "src/model/neuron-id.h"
#include "src/model/tokenizer.h"

namespace interp::model {

// The GGUF name of a Hugging Face tensor name without prefix ("model.layers.3.mlp.down_proj.weight"
// → "blk.3.ffn_down.weight"); "" for a name llama.cpp's LLaMA has no tensor for.
std::string gguf_tensor_name(const std::string& hf_name);

// The LLaMA part of a GGUF's metadata as a config (rope_interleaved set, and rope_freq_factors
// from a rope_freqs.weight tensor); throws Error naming the file and the key or tensor when
// general.architecture is not llama or a key llama.cpp requires is missing or out of range. Values llama.cpp computes and interp does not (an unknown rope scaling type)
// become forward_refusal, as config.json's do.
LlamaConfig gguf_llama_config(const GgufFile& file);
// Its vocabulary (tokenizer.ggml.*) as a tokenizer; an unavailable one when the file has none.
Tokenizer gguf_tokenizer(const GgufFile& file, int64_t vocab_rows);

// What `interp convert --type` writes (llama.cpp's file types): one type for every 2-D weight, or
// Q4_K_M, llama.cpp's mixture: Q6_K for output.weight, and for attn_v and ffn_down in the layers
// llama.cpp gives more bits (the first and last eighth, and every third layer between); Q4_K for
// the rest.
enum class GgufFileType { f32, f16, bf16, q8_0, q6_k, q4_k_m };
std::optional<GgufFileType> gguf_file_type(std::string_view name);  // "q4_k_m"; nullopt when unknown
// The type a 2-D weight of `cols` elements per row gets. A row that is not whole blocks of its
// type falls back as llama.cpp's quantiser falls back: to Q8_0 when it is whole blocks of 32, else F16.
DType gguf_weight_type(GgufFileType type, const std::string& gguf_name, int64_t n_layers, int64_t cols);

// Writes `ck` as a GGUF file llama.cpp loads: 2-D weights as gguf_weight_type gives them, norms and
// biases as F32, llama 3 rope scaling as the rope_freqs.weight factors llama.cpp's converter
// writes, the vocabulary padded to the embedding's rows with [PAD<id>] pieces, and interp's own
// keys interp.source_fingerprint (ck's) and interp.provenance (`provenance`, JSON text). Throws
// Error, one line, for what llama.cpp's LLaMA cannot compute: an activation other than silu,
// dynamic rope scaling, no tokenizer. `ck` may be a GGUF itself: its weights are dequantised and
// written in the new type, in the order they are in, under the source fingerprint it records.
// Progress on stderr unless `quiet`. Returns the number of weights that fell back to a wider type.
int checkpoint_write_gguf(const Checkpoint& ck, GgufFileType type, const std::string& path, const std::string& provenance,
                          bool quiet = false);

// A neuron set in add mode as llama.cpp's control vector: general.architecture "controlvector",
// controlvector.model_hint "llama", controlvector.layer_count, and per layer N holding neurons a
// tensor direction.N (F32, d_model) = Σ α·v over its neurons, v the value vector (down_proj's
// column). llama.cpp adds direction.N to block N's output at every position, which is what
// adding α to each neuron's activation adds to the residual stream. Layer 0's output cannot be
// steered in llama.cpp: its neurons are refused (Error naming them). Returns the layers written.
int control_vector_write(const Checkpoint& ck, const std::vector<NeuronId>& neurons, float alpha, const std::string& path,
                         const std::string& provenance);

}  // namespace interp::model
