#include "src/vla/policy-model.h"

#include "src/core/error.h"
#include "src/vision/openvla-vision.h"
#include "src/vla/openvla.h"
#include "src/vla/policy.h"

namespace interp::vla {

std::unique_ptr<PolicyModel> policy_open(const std::string& dir, const OpenVlaOptions& openvla, int threads) {
    if (vision::has_vision(model::Checkpoint(dir))) return std::make_unique<OpenVlaModel>(dir, threads, openvla);
    if (!openvla.unnorm_key.empty())
        fail(dir, ": --unnorm-key chooses an OpenVLA checkpoint's norm_stats, and this policy has none (it sees no images)");
    if (openvla.activations != model::Activations::f32)
        fail(dir, ": --activations bf16 rounds an OpenVLA checkpoint's activations; this policy folder computes in f32");
    if (openvla.center_crop) fail(dir, ": --center-crop crops an OpenVLA checkpoint's camera frames; this policy folder sees no images");
    return std::make_unique<VlaModel>(dir);
}

}  // namespace interp::vla
