#include "src/steer/controller.h"

#include <algorithm>

#include "src/core/error.h"

namespace interp::steer {

bool StaticController::control(const ControlInput&, std::span<float> alpha) {
    std::fill(alpha.begin(), alpha.end(), static_cast<float>(c_));
    return true;
}

PidController::PidController(const PidParams& params) : p_(params) {
    if (p_.window < 1) fail("pid: the integral window must be at least 1 step (got ", p_.window, ")");
    if (!(p_.lo <= p_.hi)) fail("pid: alpha's range [", p_.lo, ", ", p_.hi, "] is empty");
}

void PidController::reset() {
    errors_.clear();
    last_ = 0;
}

bool PidController::control(const ControlInput& input, std::span<float> alpha) {
    const double e = input.target - input.value;
    const double previous = errors_.empty() ? e : errors_.back();
    errors_.push_back(e);
    if (static_cast<int>(errors_.size()) > p_.window) errors_.pop_front();
    double integral = 0;
    for (double x : errors_) integral += x;
    last_ = std::clamp(p_.kp * e + p_.ki * integral + p_.kd * (e - previous), p_.lo, p_.hi);
    std::fill(alpha.begin(), alpha.end(), static_cast<float>(last_));
    return true;
}

}  // namespace interp::steer
