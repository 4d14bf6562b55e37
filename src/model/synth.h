// Synthetic LLaMA checkpoints in Hugging Face layout, the fixture every test and benchmark stands
// on: config.json, safetensors (one file or shards with an index), and a SentencePiece
// tokenizer.model trained on generated text. Weights are seeded random numbers, except planted
// concept neurons: the value vector (down_proj column) of a planted neuron points along the
// lm_head rows of its tokens, scaled so each of them gets logit log(V) + 10 and the vocabulary
// projection must rank them first. The plants are recorded in config.json ("interp_synthetic"),
// which is how tests know the answer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/core/dtype.h"

namespace interp::model {

enum class SynthLayout {
    llama,    // plain LlamaForCausalLM
    openvla,  // OpenVLA: "language_model." prefix, LLaMA config under text_config, a <PAD> row and
              // padding of the vocabulary to a multiple of 64, norm_stats, a small projector
};

struct Plant {
    std::vector<std::string> words;  // one word, or several for a planted polysemantic neuron
    int64_t layer = 0;
    int64_t index = 0;  // neuron within the layer's d_ff
};

// One vision tower of the openvla layout, in timm's tensor names (vision/vit.h reads them).
struct SynthTower {
    int64_t width = 32, depth = 3, heads = 2, mlp = 64, registers = 0;
    bool class_token = false, layer_scale = false;
    std::string timm_id;  // config.json's timm_model_ids entry; "" writes vision_heads instead
};

struct SynthParams {
    int64_t layers = 4;
    int64_t d_model = 64;
    int64_t d_ff = 256;
    int64_t n_heads = 4;
    int64_t n_kv_heads = 0;  // 0: same as n_heads
    int64_t vocab = 1024;    // tokenizer pieces; embedding rows are padded beyond it for openvla
    DType dtype = DType::F32;
    int shards = 1;
    SynthLayout layout = SynthLayout::llama;
    // openvla: the fused backbone (DINOv2-like first, SigLIP-like second) at 224 pixels in 14-pixel
    // patches, and the projector fc1 (4 × their widths) -> fc2 -> fc3 into d_model.
    //                           width depth heads mlp registers class_token layer_scale timm_id
    std::vector<SynthTower> towers = {{32, 3, 2, 64, 4, true, true, ""}, {48, 3, 3, 96, 0, false, false, ""}};
    bool tie_embeddings = false;
    uint64_t seed = 0;
    std::vector<Plant> plants;
    bool quiet = false;  // no progress output
};

// Parses "up@3:17,down@5:2,up+lift@6:0" (word[+word...]@layer:index, comma-separated).
std::vector<Plant> synth_parse_plants(const std::string& spec);

// Named shapes: "openvla-7b" (32 layers of 4096 x 11008, 32 heads, 32000 pieces padded to 32064
// rows, bf16, 3 shards, OpenVLA layout with DINOv2 ViT-L/14-reg4 and SigLIP SO400M/14 towers) and
// "tiny" (the defaults above).
SynthParams synth_preset(const std::string& name);

// Rows of the embedding matrices for `params` (the tokenizer's pieces, plus padding for openvla).
int64_t synth_vocab_rows(const SynthParams& params);

// Writes the checkpoint to `out_dir`, atomically: built in a temporary folder beside it and
// renamed into place. An existing non-empty `out_dir` is refused unless `replace` is set.
void synth_write(const std::string& out_dir, const SynthParams& params, bool replace);

}  // namespace interp::model
