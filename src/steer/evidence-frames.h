// The scene at chosen steps of an evidence file's episodes (the report shows a neuron's top steps
// with the frame of each moment). Each episode is run again as interp evidence ran it — unsteered,
// from its task and seed — up to its last chosen step, and the front camera renders every chosen
// step before its action is applied (the state the policy saw, as `sim --frames` renders it).
#pragma once

#include <cstddef>
#include <map>
#include <utility>
#include <vector>

#include "src/core/png.h"
#include "src/steer/evidence-read.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

// (episode index in the file, control step)
using EvidenceStepKey = std::pair<size_t, size_t>;

// Throws Error naming the evidence file, the episode and the step when a step's phrase or command
// differs from what the file recorded (the policy or the simulator is not the one it was made
// with), or a key is outside the file's episodes. Shows the replay's progress unless `quiet`.
std::map<EvidenceStepKey, RgbImage> evidence_frames(const vla::PolicyModel& model, const Evidence& evidence,
                                                    const std::vector<EvidenceStepKey>& steps, int width, int height, bool quiet = false);

}  // namespace interp::steer
