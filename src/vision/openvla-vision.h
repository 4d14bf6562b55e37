// OpenVLA's image path up to the language model: the fused backbone's two towers (DINOv2 first,
// SigLIP second, vision/vit.h) on one six-channel image, their per-patch features concatenated
// DINOv2-first, and the projector fc1 → GELU → fc2 → GELU → fc3 into the LLaMA width. The result,
// one row per patch, is what the prompt carries right after BOS.
//
// Heads, which no tensor holds: from each tower's timm_model_ids entry in config.json for the
// towers OpenVLA ships (and other timm ViT sizes whose head count is fixed), else from
// config.json's vision_heads (one number per tower). The image side from image_sizes (224).
// OpenVlaVision is read-only after construction and may be shared by threads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/model/checkpoint.h"
#include "src/vision/vit.h"

namespace interp::vision {

// The tensor names of OpenVLA's towers and projector.
inline constexpr const char* kFeaturizer = "vision_backbone.featurizer.";
inline constexpr const char* kFusedFeaturizer = "vision_backbone.fused_featurizer.";

// Whether the checkpoint holds an image path (the first tower's patch embedding).
bool has_vision(const model::Checkpoint& ck);

class OpenVlaVision {
public:
    // Throws Error, one line naming config.json or the tensor at fault: a tower or projector tensor
    // missing or mis-shaped, a head count that cannot be known, towers of different patch grids.
    explicit OpenVlaVision(const model::Checkpoint& ck);

    const VitTower& featurizer() const { return towers_[0]; }
    const VitTower& fused_featurizer() const { return towers_[1]; }
    int64_t image() const { return image_; }       // pixels per side
    int64_t patches() const { return featurizer().shape().patches(); }
    int64_t width() const { return d_model_; }     // of each projected row
    int64_t projector_hidden() const { return fc1_.rows(); }
    double projector_flops() const;
    // Tensors of the image path that it does not read (final norms, the pooling head, last blocks).
    std::vector<std::string> unused() const;

    // `pixels`: 6 × image × image (channels 0-2 normalised for DINOv2, 3-5 for SigLIP, vision/image.h).
    // Returns patches × (featurizer width + fused width): the towers' features, DINOv2 first.
    // `activations`: how the products multiply BF16 weights (model/engine.h).
    std::vector<float> features(const float* pixels, int threads, model::Activations activations = model::Activations::f32) const;
    // The features through the projector: patches × width().
    std::vector<float> project(const std::vector<float>& features, int threads,
                               model::Activations activations = model::Activations::f32) const;

private:
    std::vector<VitTower> towers_;
    int64_t image_ = 0, d_model_ = 0;
    model::WeightView fc1_, fc2_, fc3_;
    std::vector<float> fc1_b_, fc2_b_, fc3_b_;
};

}  // namespace interp::vision
