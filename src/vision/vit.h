// One vision tower of OpenVLA's fused backbone: a timm VisionTransformer as OpenVLA loads it
// (DINOv2 ViT-L/14 with a class token, registers and LayerScale; SigLIP SO400M/14 without them),
// read from the checkpoint's mapping and run on one image.
//
// The computation (docs/DESIGN.md, "OpenVLA's image path"): the image's P×P patches, row-major,
// through the patch embedding (a stride-P convolution, as a matrix product); the learned position
// embeddings added to the patches; the class token and the registers prepended (in that order);
// then pre-norm blocks
//   x += ls1 ⊙ proj(attention(LayerNorm1(x)))      (qkv with bias, heads inside each third)
//   x += ls2 ⊙ fc2(GELU(fc1(LayerNorm2(x))))       (exact erf GELU; ls = 1 without LayerScale)
// with LayerNorm eps 1e-6 and attention over every token (no mask). The tower's output is the
// output of block depth − 2 (OpenVLA reads get_intermediate_layers at the second-to-last block),
// without the final norm and with the prefix tokens dropped: one row per patch. The blocks after
// it are not run.
//
// Shapes come from the tensors; the head count, which no tensor holds, from the caller.
// VitTower is read-only after construction and may be shared by threads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/model/checkpoint.h"
#include "src/model/engine.h"  // Activations

namespace interp::vision {

struct VitShape {
    int64_t width = 0, depth = 0, heads = 0, mlp = 0;
    int64_t patch = 0, image = 0, grid = 0;  // patch side, image side (pixels), patches per side
    int64_t registers = 0;
    bool class_token = false, layer_scale = false;
    int64_t read_block = 0;  // the block whose output is the tower's: depth − 2

    int64_t patches() const { return grid * grid; }
    int64_t prefix() const { return (class_token ? 1 : 0) + registers; }
    int64_t tokens() const { return prefix() + patches(); }
    // Multiply-adds ×2 of one image up to the block read: patch embedding, blocks, attention.
    double flops() const;
};

class VitTower {
public:
    // The tower whose tensors start with `prefix` ("vision_backbone.featurizer."). Throws Error
    // naming the tensor at fault: missing, not floating point, or of a shape that disagrees with
    // the others (or with `heads` and `image`).
    VitTower(const model::Checkpoint& ck, const std::string& prefix, int64_t heads, int64_t image);

    const std::string& prefix() const { return prefix_; }
    const VitShape& shape() const { return shape_; }
    // Tensors under the prefix that the path does not read (the final norm, SigLIP's pooling head,
    // the blocks after the one read).
    const std::vector<std::string>& unused() const { return unused_; }

    // `pixels`: 3 × image × image normalised values, channel-major (CHW). Returns patches × width.
    std::vector<float> forward(const float* pixels, int threads, model::Activations activations = model::Activations::f32) const;

private:
    // The matrices stay in the mapping; vectors (norms, biases, LayerScale) are kept as f32.
    struct Block {
        model::WeightView qkv, proj, fc1, fc2;
        std::vector<float> norm1_w, norm1_b, qkv_b, proj_b, ls1, norm2_w, norm2_b, fc1_b, fc2_b, ls2;
    };
    std::string prefix_;
    VitShape shape_;
    model::WeightView patch_w_;            // [width, 3 · patch · patch]: the convolution as a matrix
    std::vector<float> patch_b_, pos_, prefix_rows_;  // pos: patches × width; prefix rows: class, registers
    std::vector<Block> blocks_;  // 0 .. read_block
    std::vector<std::string> unused_;
};

// y (T × W.rows()) = x (T × W.cols()) · Wᵀ + b: one linear layer with its bias (W.rows() values).
void linear_bias(const model::WeightView& W, const std::vector<float>& b, const float* x, int64_t T, float* y, int threads,
                 model::Activations activations = model::Activations::f32);

// A tensor's values as f32 (for the small ones: norms, biases, tokens).
std::vector<float> tensor_f32(const model::WeightView& w);

// LayerNorm of each of `rows` rows of `d` values, eps 1e-6, with weight and bias.
void layer_norm(const float* x, int64_t rows, int64_t d, const float* weight, const float* bias, float* y);

}  // namespace interp::vision
