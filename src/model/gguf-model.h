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

#include <string>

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

// The LLaMA part of a GGUF's metadata as a config (rope_interleaved set); throws Error naming the
// file and the key when general.architecture is not llama or a key llama.cpp requires is missing
// or out of range. Values llama.cpp computes and interp does not (an unknown rope scaling type)
// become forward_refusal, as config.json's do.
LlamaConfig gguf_llama_config(const GgufFile& file);
// Its vocabulary (tokenizer.ggml.*) as a tokenizer; an unavailable one when the file has none.
Tokenizer gguf_tokenizer(const GgufFile& file, int64_t vocab_rows);

// Writes `ck` as a GGUF file llama.cpp loads: 2-D weights as `type` (F32, F16, BF16 or Q8_0; a
// Q8_0 weight whose rows are not whole blocks of 32 is written F16 instead), norms and biases as
// F32, the vocabulary padded to the embedding's rows with [PAD<id>] pieces, and interp's own keys
// interp.source_fingerprint (ck's) and interp.provenance (`provenance`, JSON text). Throws Error,
// one line, for what llama.cpp's LLaMA cannot compute: an activation other than silu, rope
// scaling other than linear, no tokenizer. Returns the number of weights written F16 instead of Q8_0.
int checkpoint_write_gguf(const Checkpoint& ck, DType type, const std::string& path, const std::string& provenance);

// A neuron set in add mode as llama.cpp's control vector: general.architecture "controlvector",
// controlvector.model_hint "llama", controlvector.layer_count, and per layer N holding neurons a
// tensor direction.N (F32, d_model) = Σ α·v over its neurons, v the value vector (down_proj's
// column). llama.cpp adds direction.N to block N's output at every position, which is what
// adding α to each neuron's activation adds to the residual stream. Layer 0's output cannot be
// steered in llama.cpp: its neurons are refused (Error naming them). Returns the layers written.
int control_vector_write(const Checkpoint& ck, const std::vector<NeuronId>& neurons, float alpha, const std::string& path,
                         const std::string& provenance);

}  // namespace interp::model
