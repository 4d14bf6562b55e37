// Loads a scene and resolves the names the rest of src/sim relies on.
#include "src/sim/scene.h"

#include <cmath>
#include <filesystem>

#include "src/core/error.h"
#include "src/sim/env.h"
#include "src/sim/mujoco-messages.h"

namespace interp::sim {

namespace {

int require_id(const mjModel* m, mjtObj type, const std::string& name, const char* what, const std::string& path) {
    int id = mj_name2id(m, type, name.c_str());
    if (id < 0) fail(path, ": no ", what, " '", name, "' (scenes include robot.xml, which defines the arm)");
    return id;
}

// True when `body` is `root` or hangs below it in the kinematic tree.
bool descends_from(const mjModel* m, int body, int root) {
    for (int b = body; b > 0; b = m->body_parentid[b])
        if (b == root) return true;
    return false;
}

}  // namespace

std::shared_ptr<const Scene> Scene::load(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code status;  // a name the file system refuses (too long, say) is answered, not thrown
    if (!fs::exists(path, status)) fail(path, status ? ": cannot be opened: " + status.message() : ": no such scene file");
    mujoco_messages_install();
    char error[1024] = "";
    mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
    if (!m) {
        std::string message = error;
        for (char& c : message)
            if (c == '\n') c = ' ';
        while (!message.empty() && message.back() == ' ') message.pop_back();
        fail(path, ": not a valid MuJoCo scene: ", message.empty() ? "unknown error" : message);
    }
    std::shared_ptr<Scene> owner(new Scene);
    Scene& scene = *owner;
    scene.model_ = m;
    scene.path_ = path;

    for (int j = 0; j < kArmJoints; ++j) {
        std::string name = "joint" + std::to_string(j + 1);
        int joint = require_id(m, mjOBJ_JOINT, name, "arm joint", path);
        if (m->jnt_type[joint] != mjJNT_HINGE) fail(path, ": arm joint '", name, "' must be a hinge");
        scene.arm_qpos[j] = m->jnt_qposadr[joint];
        scene.arm_dof[j] = m->jnt_dofadr[joint];
        scene.arm_lower[j] = m->jnt_range[2 * joint];
        scene.arm_upper[j] = m->jnt_range[2 * joint + 1];
        scene.arm_actuator[j] = require_id(m, mjOBJ_ACTUATOR, name, "arm actuator", path);
    }
    scene.gripper_actuator = require_id(m, mjOBJ_ACTUATOR, "gripper", "actuator", path);
    const char* fingers[2] = {"finger_left", "finger_right"};
    for (int f = 0; f < 2; ++f) {
        scene.finger_qpos[f] = m->jnt_qposadr[require_id(m, mjOBJ_JOINT, fingers[f], "finger joint", path)];
        scene.finger_geom[f] = require_id(m, mjOBJ_GEOM, fingers[f], "finger geom", path);
    }
    scene.grip_site = require_id(m, mjOBJ_SITE, "grip", "site", path);
    scene.table_body = require_id(m, mjOBJ_BODY, "table", "body", path);
    if (std::fabs(m->opt.timestep * kPhysicsStepsPerControl - 1.0 / kControlHz) > 1e-9)
        fail(path, ": timestep is ", m->opt.timestep, " s; the 20 Hz controller steps ", kPhysicsStepsPerControl,
             " times per action, so it must be ", 1.0 / kControlHz / kPhysicsStepsPerControl, " s (as in robot.xml)");

    int link0 = require_id(m, mjOBJ_BODY, "link0", "body", path);
    for (int b = 1; b < m->nbody; ++b) {
        if (descends_from(m, b, link0) || b == scene.table_body) continue;  // the robot and its table
        const char* name = mj_id2name(m, mjOBJ_BODY, b);
        if (!name) continue;
        SceneBody body;
        body.name = name;
        body.body = b;
        if (m->body_jntnum[b] > 0) {
            if (m->body_parentid[b] != 0)
                fail(path, ": object '", name, "' has a joint but is not a child of the worldbody");
            body.joint = m->body_jntadr[b];
            body.qpos = m->jnt_qposadr[body.joint];
            body.dof = m->jnt_dofadr[body.joint];
        }
        scene.bodies_.push_back(body);
    }
    return owner;
}

Scene::~Scene() {
    if (model_) mj_deleteModel(model_);
}

const SceneBody& Scene::body(const std::string& name, const std::string& where) const {
    for (const SceneBody& b : bodies_)
        if (b.name == name) return b;
    fail(where, ": no object '", name, "' in scene ", path_);
}

bool Scene::has_body(const std::string& name) const {
    for (const SceneBody& b : bodies_)
        if (b.name == name) return true;
    return false;
}

std::string sim_assets_dir() { return INTERP_SIM_DIR "/assets"; }
std::string sim_suites_dir() { return INTERP_SIM_DIR "/suites"; }

}  // namespace interp::sim
