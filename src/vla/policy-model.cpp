#include "src/vla/policy-model.h"

#include "src/core/error.h"
#include "src/vision/openvla-vision.h"
#include "src/vla/openvla.h"
#include "src/vla/policy.h"

namespace interp::vla {

std::unique_ptr<PolicyModel> policy_open(const std::string& dir, const std::string& unnorm_key, bool center_crop) {
    // Episodes run side by side on threads, each on one: the engine's own threads stay at 1.
    if (vision::has_vision(model::Checkpoint(dir))) return std::make_unique<OpenVlaModel>(dir, 1, unnorm_key, center_crop);
    if (!unnorm_key.empty())
        fail(dir, ": --unnorm-key chooses an OpenVLA checkpoint's norm_stats; this policy folder has no image path and none");
    if (center_crop) fail(dir, ": --center-crop crops an OpenVLA checkpoint's camera frames; this policy folder sees no images");
    return std::make_unique<VlaModel>(dir);
}

}  // namespace interp::vla
