// What the embedded VLA sees: a simulator observation turned into the prefix vectors its projector
// reads after BOS, one vector per entity (the robot first, then each movable object of the scene),
// as OpenVLA turns an image into patch vectors. No privileged planner state goes in (not the
// expert's stage, not which object is held): only what a camera and the arm's own sensors give.
//
// Every vector has the same `dim()` values: an identity one-hot (index 0 the robot, 1 + k the
// layout's k-th object name), then kValues numbers:
//   robot:  tool-centre position minus the workspace centre (x5), tool velocity as m per control
//           step over kVelocityScale, gripper opening over its 8 cm range, height above the table
//           (x5), the previous action (Δx, Δy, Δz over kVelocityScale, gripper), and 0s;
//   object: its position relative to the tool centre (x10), the same clipped to ±1 after x30 (the
//           last centimetres of a grasp), its position minus the workspace centre (x5), cos and
//           sin of its yaw.
// Unused slots (a scene with fewer objects than the layout has slots) are all zero.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/sim/env.h"
#include "src/sim/scene.h"

namespace interp::vla {

inline constexpr int64_t kValues = 12;             // numbers after the identity one-hot
inline constexpr double kVelocityScale = 0.012;    // m per control step that encodes as 1

struct ObservationLayout {
    std::vector<std::string> objects;  // every object name the model knows, in identity order
    int64_t slots = 0;                 // prefix vectors: 1 (robot) + the most objects of any scene

    int64_t dim() const { return 1 + static_cast<int64_t>(objects.size()) + kValues; }

    // config.json's "observation" object: {"encoding": "interp.observation/1", "objects": [...],
    // "slots": N, "dim": D}. from_json throws Error naming `where` and the field at fault.
    nlohmann::ordered_json to_json() const;
    static ObservationLayout from_json(const nlohmann::json& j, const std::string& where);
};

// The layout that covers these scenes: their movable bodies' names in first-seen order, and room
// for the scene with the most.
ObservationLayout layout_for(const std::vector<const sim::Scene*>& scenes);

// Throws Error "`where`: ..." when the scene has a movable body the layout does not name or more
// movable bodies than the layout has object slots (a model trained on other suites).
void layout_check(const ObservationLayout& layout, const sim::Scene& scene, const std::string& where);

// Writes slots * dim floats to `out`. `previous` is the action applied before this observation
// (the gripper open and no motion at the first step). Throws Error for an object the layout does
// not name (call layout_check once per scene to fail early).
void encode_observation(const ObservationLayout& layout, const sim::Observation& observation,
                        const sim::Action& previous, float* out);

}  // namespace interp::vla
