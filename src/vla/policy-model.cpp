#include "src/vla/policy-model.h"

#include "src/vision/openvla-vision.h"
#include "src/vla/openvla.h"
#include "src/vla/policy.h"

namespace interp::vla {

std::unique_ptr<PolicyModel> policy_open(const std::string& dir) {
    // Episodes run side by side on threads, each on one: the engine's own threads stay at 1.
    if (vision::has_vision(model::Checkpoint(dir))) return std::make_unique<OpenVlaModel>(dir, 1);
    return std::make_unique<VlaModel>(dir);
}

}  // namespace interp::vla
