// A MuJoCo scene: the arm of assets/robot.xml on a table, plus the objects and fixtures of one
// suite. The mjModel is read-only once loaded; everything that changes lives in sim::Env (mjData),
// the MuJoCo mjModel/mjData split. Loading resolves, once, every name the env, the tasks and the
// expert use, so a malformed or incomplete scene file fails here with one line naming the file.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

namespace interp::sim {

inline constexpr int kArmJoints = 7;
// Geom groups for mj_ray that see everything but the arm (robot.xml puts the arm's geoms in
// group 1): rays cast to find objects, supports and ceilings pass through the arm.
inline constexpr mjtByte kRayGroupsWithoutArm[mjNGROUP] = {1, 0, 1, 1, 1, 1};

// A named body the tasks talk about: a movable object (free joint), a drawer (slide joint) or a
// fixed fixture (no joint).
struct SceneBody {
    std::string name;
    int body = -1;
    int joint = -1;     // its free or slide joint, -1 for a fixture
    int qpos = -1;      // qpos address of that joint
    int dof = -1;       // dof address of that joint
    bool movable() const { return joint >= 0; }
};

class Scene {
public:
    // Loads an MJCF file (its <include>s resolve next to it). Throws Error "path: ..." when MuJoCo
    // rejects it or when the arm, the grip site, the gripper or the table is missing.
    static std::shared_ptr<const Scene> load(const std::string& path);
    ~Scene();
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;

    const mjModel* model() const { return model_; }
    const std::string& path() const { return path_; }

    // Every body with a name that is not part of the arm or the table (objects, drawers, fixtures).
    const std::vector<SceneBody>& bodies() const { return bodies_; }
    // The body called `name`; throws Error "`where`: no object 'name' in scene path".
    const SceneBody& body(const std::string& name, const std::string& where) const;
    bool has_body(const std::string& name) const;

    // Indices into the model.
    std::array<int, kArmJoints> arm_qpos{}, arm_dof{}, arm_actuator{};
    std::array<double, kArmJoints> arm_lower{}, arm_upper{};
    int gripper_actuator = -1;
    int finger_qpos[2] = {-1, -1};
    int finger_geom[2] = {-1, -1};
    int grip_site = -1;
    int table_body = -1;

private:
    Scene() = default;
    mjModel* model_ = nullptr;
    std::string path_;
    std::vector<SceneBody> bodies_;
};

// Where the suites' scene and task files live (src/sim/assets and src/sim/suites in the source tree).
std::string sim_assets_dir();
std::string sim_suites_dir();

}  // namespace interp::sim
