// Vocabulary projection of FFN neurons (Geva et al. 2022; Haon et al. 2025). The value vector of
// neuron (l, i) is column i of layers.l.mlp.down_proj.weight; its logits are z = W_out v with
// W_out = lm_head (or embed_tokens), optionally after the model's final RMSNorm; p = softmax(z)
// over every row of W_out, padding rows included. Per neuron we keep the top-k token ids and
// probabilities, the log-sum-exp of z, and the semantic embedding sem = sum_topk p(w) e(w) with
// e = embed_tokens (its norm always, the vector itself on request).
//
// Logits are never held for a whole layer: neurons go in blocks, the vocabulary in tiles, and
// softmax, log-sum-exp and top-k are folded over each tile while it is in cache. The matrix
// product is OpenBLAS sgemm (f32 path) or, for BF16 weights on CPUs with AVX512-BF16, a BF16
// kernel reading the memory-mapped weights directly (src/core/gemm-bf16.h); quantised weights are
// dequantised a tile at a time for either.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "src/model/checkpoint.h"

namespace interp {

enum class Unembed { lm_head, embed_tokens };
enum class ProjectionKernel { automatic, f32, bf16 };

struct ProjectionOptions {
    int k = 20;                                  // top tokens kept per neuron
    bool final_norm = false;                     // apply model.norm to v before W_out
    Unembed unembed = Unembed::lm_head;          // W_out
    // automatic: bf16 for BF16 weights on AVX512-BF16 CPUs without final_norm (where it is exact
    // up to summation order), and for quantised GGUF weights (dequantised and rounded to bf16: 2^-9
    // relative, against Q4_K's few percent); f32 otherwise. bf16 with final_norm rounds the
    // normalised vectors.
    ProjectionKernel kernel = ProjectionKernel::automatic;
    int threads = 0;                             // 0: every core
    bool keep_sem = false;                       // also return the semantic embeddings themselves
};

// Neurons go through the matrix product this many at a time. A layer cut into ranges at multiples
// of it projects to the same bits as the whole layer (the blocks are the same).
inline constexpr int64_t kProjectionBlock = 2048;

// The projection of neurons first_neuron .. first_neuron + neurons - 1 of one layer (all d_ff of
// them from project_layer), rows in neuron order.
struct LayerProjection {
    int64_t layer = 0, first_neuron = 0, neurons = 0, k = 0, d_model = 0;
    std::vector<int32_t> topk_ids;   // [neurons, k], by descending probability (ties: lower id first)
    std::vector<float> topk_probs;   // [neurons, k]
    std::vector<float> lse;          // [neurons] log-sum-exp of the logits
    std::vector<float> sem_norm;     // [neurons] |sem|
    std::vector<float> sem;          // [neurons, d_model] when keep_sem, else empty
};

// The kernel `options` resolve to for this checkpoint (automatic -> bf16 or f32). Throws Error
// when bf16 is asked for but the weights or the CPU do not allow it.
ProjectionKernel projection_kernel(const model::Checkpoint& ck, const ProjectionOptions& options);
const char* projection_kernel_name(ProjectionKernel k);  // "f32", "bf16"
// One line on the kernel `options` resolve to and why, for the run's summary: the CPU feature
// looked for, the weights' types, and the floor the kernel is measured against in bench/projection
// ("kernel bf16: AVX512-BF16 found, BF16 weights read in place; floor: the same run's sgemm").
std::string projection_kernel_summary(const model::Checkpoint& ck, const ProjectionOptions& options);

// Projects every neuron of `layer`. `progress(n)` is called as blocks of n neurons finish.
LayerProjection project_layer(const model::Checkpoint& ck, int64_t layer, const ProjectionOptions& options,
                              const std::function<void(int64_t)>& progress = {});
// Projects neurons [begin, end) of `layer` (end -1: through the last).
LayerProjection project_neurons(const model::Checkpoint& ck, int64_t layer, int64_t begin, int64_t end, const ProjectionOptions& options,
                                const std::function<void(int64_t)>& progress = {});

// The `k` tokens neuron (layer, index)'s value vector pushes down most: the lowest logits of
// W_out·v (v through model.norm first when options.final_norm), lowest first, as (id, logit).
// One neuron at a time in f32 (the report's cards; the cache keeps only the top).
std::vector<std::pair<int32_t, float>> bottom_tokens(const model::Checkpoint& ck, int64_t layer, int64_t index, int k,
                                                      const ProjectionOptions& options);

}  // namespace interp
