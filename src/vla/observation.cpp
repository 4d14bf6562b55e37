// The prefix encoding of an observation (see observation.h for the layout of a vector).
#include "src/vla/observation.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"

namespace interp::vla {

namespace {

constexpr double kPositionScale = 5, kRelativeScale = 10, kNearScale = 30;

double workspace_centre(int axis) { return 0.5 * (sim::kWorkspaceLow[axis] + sim::kWorkspaceHigh[axis]); }

int64_t object_identity(const ObservationLayout& layout, const std::string& name) {
    const auto it = std::find(layout.objects.begin(), layout.objects.end(), name);
    return it == layout.objects.end() ? -1 : 1 + (it - layout.objects.begin());
}

// Rotation about z of a unit quaternion (w x y z).
double yaw_of(const std::array<double, 4>& q) {
    return std::atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
}

}  // namespace

nlohmann::ordered_json ObservationLayout::to_json() const {
    return {{"encoding", "interp.observation/1"}, {"objects", objects}, {"slots", slots}, {"dim", dim()}};
}

ObservationLayout ObservationLayout::from_json(const nlohmann::json& j, const std::string& where) {
    if (!j.is_object()) fail(where, ": expected an object");
    if (j.value("encoding", std::string()) != "interp.observation/1")
        fail(where, ".encoding: expected \"interp.observation/1\"");
    ObservationLayout layout;
    if (!j.contains("objects") || !j["objects"].is_array()) fail(where, ".objects: expected an array of names");
    for (const auto& name : j["objects"]) {
        if (!name.is_string() || name.get<std::string>().empty()) fail(where, ".objects: expected non-empty names");
        if (object_identity(layout, name.get<std::string>()) >= 0) fail(where, ".objects: '", name.get<std::string>(), "' twice");
        layout.objects.push_back(name.get<std::string>());
    }
    if (!j.contains("slots") || !j["slots"].is_number_integer() || j["slots"].get<int64_t>() < 1)
        fail(where, ".slots: expected a positive integer");
    layout.slots = j["slots"].get<int64_t>();
    if (!j.contains("dim") || !j["dim"].is_number_integer() || j["dim"].get<int64_t>() != layout.dim())
        fail(where, ".dim: expected ", layout.dim(), " (1 + ", layout.objects.size(), " objects + ", kValues, " values)");
    return layout;
}

ObservationLayout layout_for(const std::vector<const sim::Scene*>& scenes) {
    ObservationLayout layout;
    for (const sim::Scene* scene : scenes) {
        int64_t movable = 0;
        for (const sim::SceneBody& b : scene->bodies()) {
            if (!b.movable()) continue;
            ++movable;
            if (object_identity(layout, b.name) < 0) layout.objects.push_back(b.name);
        }
        layout.slots = std::max(layout.slots, 1 + movable);
    }
    if (layout.slots == 0) layout.slots = 1;
    return layout;
}

void layout_check(const ObservationLayout& layout, const sim::Scene& scene, const std::string& where) {
    int64_t movable = 0;
    for (const sim::SceneBody& b : scene.bodies()) {
        if (!b.movable()) continue;
        ++movable;
        if (object_identity(layout, b.name) < 0)
            fail(where, ": the observation layout has no object '", b.name, "' of scene ", scene.path(),
                 " (the model was trained on other suites)");
    }
    if (1 + movable > layout.slots)
        fail(where, ": scene ", scene.path(), " has ", movable, " movable objects, the observation layout room for ",
             layout.slots - 1);
}

void encode_observation(const ObservationLayout& layout, const sim::Observation& o, const sim::Action& previous,
                        float* out) {
    const int64_t D = layout.dim(), values = D - kValues;
    std::fill(out, out + layout.slots * D, 0.0f);
    if (static_cast<int64_t>(o.objects.size()) + 1 > layout.slots)
        fail("observation: ", o.objects.size(), " objects, the layout has room for ", layout.slots - 1);
    float* robot = out;
    robot[0] = 1;
    float* v = robot + values;
    for (int a = 0; a < 3; ++a) {
        v[a] = static_cast<float>(kPositionScale * (o.ee_pos[a] - workspace_centre(a)));
        v[3 + a] = static_cast<float>(o.ee_vel[a] / sim::kControlHz / kVelocityScale);
    }
    v[6] = static_cast<float>(o.gripper_opening / 0.08);
    v[7] = static_cast<float>(kPositionScale * o.ee_height);
    v[8] = static_cast<float>(previous.dx / kVelocityScale);
    v[9] = static_cast<float>(previous.dy / kVelocityScale);
    v[10] = static_cast<float>(previous.dz / kVelocityScale);
    v[11] = static_cast<float>(previous.gripper);
    for (size_t k = 0; k < o.objects.size(); ++k) {
        const sim::ObjectPose& p = o.objects[k];
        const int64_t identity = object_identity(layout, p.name);
        if (identity < 0) fail("observation: object '", p.name, "' is not in the model's observation layout");
        float* slot = out + static_cast<int64_t>(k + 1) * D;
        slot[identity] = 1;
        float* w = slot + values;
        for (int a = 0; a < 3; ++a) {
            const double relative = p.pos[a] - o.ee_pos[a];
            w[a] = static_cast<float>(kRelativeScale * relative);
            w[3 + a] = static_cast<float>(std::clamp(kNearScale * relative, -1.0, 1.0));
            w[6 + a] = static_cast<float>(kPositionScale * (p.pos[a] - workspace_centre(a)));
        }
        const double yaw = yaw_of(p.quat);
        w[9] = static_cast<float>(std::cos(yaw));
        w[10] = static_cast<float>(std::sin(yaw));
    }
}

}  // namespace interp::vla
