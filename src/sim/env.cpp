// The env: reset, placing objects, the 20 Hz end-effector controller, and state queries.
#include "src/sim/env.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "src/core/error.h"

namespace interp::sim {

namespace {

constexpr double kIkDamping = 0.02;    // λ of damped least squares (m, rad)
constexpr double kPostureGain = 0.05;  // pull of the redundant DoF toward the home posture per step
constexpr double kSqueeze = 1.0;       // |ctrl| of the gripper motor at full command

}  // namespace

Env::Env(const Scene& scene) : scene_(scene) {
    data_ = mj_makeData(scene.model());
    scratch_ = mj_makeData(scene.model());
    reset();
}

Env::~Env() {
    mj_deleteData(scratch_);
    mj_deleteData(data_);
}

namespace {

// MuJoCo's error handler (sim/mujoco-messages.h) knows no model: name the scene whose simulation
// failed, and what to do about the failure a scene file can cause.
[[noreturn]] void simulation_failed(const Scene& scene, const Error& e) {
    const std::string what = e.what();
    fail(scene.path(), ": ", what, " while simulating",
         what.find("Stack overflow") != std::string::npos ? " (raise <size nstack=\"...\"/> in the scene)" : "");
}

}  // namespace

void Env::reset() {
    const mjModel* m = scene_.model();
    mj_resetData(m, data_);
    for (int j = 0; j < kArmJoints; ++j) {
        data_->qpos[scene_.arm_qpos[j]] = kStartPosture[j];
        q_cmd_[j] = kStartPosture[j];
        data_->ctrl[scene_.arm_actuator[j]] = kStartPosture[j];
    }
    for (int f = 0; f < 2; ++f) data_->qpos[scene_.finger_qpos[f]] = 0.04;
    data_->ctrl[scene_.gripper_actuator] = kSqueeze;  // open
    mj_forward(m, data_);
    const double* xmat = data_->site_xmat + 9 * scene_.grip_site;
    mju_mat2Quat(down_quat_.data(), xmat);
    target_ = ee_pos();
    last_ee_ = target_;
    ee_vel_ = {0, 0, 0};
    steps_ = 0;
}

void Env::place(const SceneBody& body, double x, double y, double yaw, double support_z) {
    const mjModel* m = scene_.model();
    if (m->jnt_type[body.joint] != mjJNT_FREE) return;
    double* q = data_->qpos + body.qpos;
    q[0] = x, q[1] = y, q[2] = 0;
    q[3] = 1, q[4] = 0, q[5] = 0, q[6] = 0;
    mj_kinematics(m, data_);
    // Stand it 1 mm above its support: a yaw turn leaves its vertical extent unchanged.
    q[2] = support_z - box(body.body).lo[2] + 0.001;
    q[3] = std::cos(yaw / 2), q[6] = std::sin(yaw / 2);
    for (int i = 0; i < 6; ++i) data_->qvel[body.dof + i] = 0;
    mj_forward(m, data_);
}

void Env::set_joint(const SceneBody& body, double position) {
    data_->qpos[body.qpos] = position;
    data_->qvel[body.dof] = 0;
    mj_forward(scene_.model(), data_);
}

void Env::settle(double seconds) {
    const mjModel* m = scene_.model();
    physics_steps(static_cast<int>(seconds / m->opt.timestep));
    last_ee_ = ee_pos();
}

void Env::physics_steps(int n) {
    const mjModel* m = scene_.model();
    try {
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j < kArmJoints; ++j) data_->qfrc_applied[scene_.arm_dof[j]] = data_->qfrc_bias[scene_.arm_dof[j]];
            mj_step(m, data_);
        }
    } catch (const Error& e) {
        simulation_failed(scene_, e);
    }
}

void Env::solve_ik() {
    const mjModel* m = scene_.model();
    using Mat67 = Eigen::Matrix<double, 6, kArmJoints>;
    using Vec7 = Eigen::Matrix<double, kArmJoints, 1>;
    jacobian_.resize(6 * m->nv);
    double* jp = jacobian_.data();
    double* jr = jp + 3 * m->nv;
    for (int iteration = 0; iteration < 2; ++iteration) {
        for (int j = 0; j < kArmJoints; ++j) scratch_->qpos[scene_.arm_qpos[j]] = q_cmd_[j];
        mj_kinematics(m, scratch_);
        mj_comPos(m, scratch_);
        mj_jacSite(m, scratch_, jp, jr, scene_.grip_site);
        Mat67 jac;
        for (int r = 0; r < 3; ++r)
            for (int j = 0; j < kArmJoints; ++j) {
                jac(r, j) = jp[r * m->nv + scene_.arm_dof[j]];
                jac(r + 3, j) = jr[r * m->nv + scene_.arm_dof[j]];
            }
        Eigen::Matrix<double, 6, 1> error;
        const double* p = scratch_->site_xpos + 3 * scene_.grip_site;
        for (int r = 0; r < 3; ++r) error(r) = target_[r] - p[r];
        double quat[4], local[3], world[3];
        mju_mat2Quat(quat, scratch_->site_xmat + 9 * scene_.grip_site);
        mju_subQuat(local, down_quat_.data(), quat);  // quat * exp(local) = down_quat
        mju_rotVecMat(world, local, scratch_->site_xmat + 9 * scene_.grip_site);
        for (int r = 0; r < 3; ++r) error(r + 3) = world[r];

        Eigen::Matrix<double, 6, 6> jjt = jac * jac.transpose();
        jjt.diagonal().array() += kIkDamping * kIkDamping;
        Eigen::Matrix<double, kArmJoints, 6> pinv = jac.transpose() * jjt.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
        Vec7 posture;
        for (int j = 0; j < kArmJoints; ++j) posture(j) = kPostureGain * (kHomePosture[j] - q_cmd_[j]);
        Vec7 dq = pinv * error + (Eigen::Matrix<double, kArmJoints, kArmJoints>::Identity() - pinv * jac) * posture;
        for (int j = 0; j < kArmJoints; ++j)
            q_cmd_[j] = std::clamp(q_cmd_[j] + dq(j), scene_.arm_lower[j], scene_.arm_upper[j]);
    }
}

void Env::step(const Action& action) {
    double delta[3] = {action.dx, action.dy, action.dz};
    const std::array<double, 3> ee = ee_pos();
    for (int a = 0; a < 3; ++a) {
        double d = std::isfinite(delta[a]) ? std::clamp(delta[a], -kMaxStep, kMaxStep) : 0.0;
        target_[a] = std::clamp(target_[a] + d, ee[a] - kMaxLead, ee[a] + kMaxLead);
        target_[a] = std::clamp(target_[a], kWorkspaceLow[a], kWorkspaceHigh[a]);
    }
    solve_ik();
    for (int j = 0; j < kArmJoints; ++j) data_->ctrl[scene_.arm_actuator[j]] = q_cmd_[j];
    double grip = std::isfinite(action.gripper) ? std::clamp(action.gripper, -1.0, 1.0) : -1.0;
    data_->ctrl[scene_.gripper_actuator] = -grip * kSqueeze;
    physics_steps(kPhysicsStepsPerControl);
    std::array<double, 3> now = ee_pos();
    for (int a = 0; a < 3; ++a) ee_vel_[a] = (now[a] - last_ee_[a]) * kControlHz;
    last_ee_ = now;
    ++steps_;
}

std::array<double, 3> Env::ee_pos() const {
    const double* p = data_->site_xpos + 3 * scene_.grip_site;
    return {p[0], p[1], p[2]};
}

Observation Env::observe() const {
    Observation obs;
    obs.step = steps_;
    obs.ee_pos = ee_pos();
    obs.ee_vel = ee_vel_;
    obs.gripper_opening = data_->qpos[scene_.finger_qpos[0]] + data_->qpos[scene_.finger_qpos[1]];
    obs.ee_height = obs.ee_pos[2];
    obs.speed_cm_s = 100.0 * std::sqrt(ee_vel_[0] * ee_vel_[0] + ee_vel_[1] * ee_vel_[1] + ee_vel_[2] * ee_vel_[2]);
    for (const SceneBody& b : scene_.bodies()) {
        if (!b.movable()) continue;
        ObjectPose pose;
        pose.name = b.name;
        for (int a = 0; a < 3; ++a) pose.pos[a] = data_->xpos[3 * b.body + a];
        for (int a = 0; a < 4; ++a) pose.quat[a] = data_->xquat[4 * b.body + a];
        obs.objects.push_back(pose);
    }
    return obs;
}

Box Env::box(int body) const {
    const mjModel* m = scene_.model();
    Box out;
    out.lo = {INFINITY, INFINITY, INFINITY};
    out.hi = {-INFINITY, -INFINITY, -INFINITY};
    for (int g = m->body_geomadr[body]; g < m->body_geomadr[body] + m->body_geomnum[body]; ++g) {
        if (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0) continue;  // visual only
        const double* s = m->geom_size + 3 * g;
        double half[3];
        switch (m->geom_type[g]) {
            case mjGEOM_SPHERE: half[0] = half[1] = half[2] = s[0]; break;
            case mjGEOM_CAPSULE: half[0] = half[1] = s[0], half[2] = s[1] + s[0]; break;
            case mjGEOM_CYLINDER: half[0] = half[1] = s[0], half[2] = s[1]; break;
            case mjGEOM_BOX:
            case mjGEOM_ELLIPSOID: half[0] = s[0], half[1] = s[1], half[2] = s[2]; break;
            default: continue;  // planes, meshes: not used by objects
        }
        const double* R = data_->geom_xmat + 9 * g;
        const double* c = data_->geom_xpos + 3 * g;
        for (int a = 0; a < 3; ++a) {
            double e = std::fabs(R[3 * a]) * half[0] + std::fabs(R[3 * a + 1]) * half[1] + std::fabs(R[3 * a + 2]) * half[2];
            out.lo[a] = std::min(out.lo[a], c[a] - e);
            out.hi[a] = std::max(out.hi[a], c[a] + e);
        }
    }
    return out;
}

bool Env::held(int body) const {
    const mjModel* m = scene_.model();
    bool touch[2] = {false, false};
    for (int c = 0; c < data_->ncon; ++c) {
        const mjContact& con = data_->contact[c];
        for (int f = 0; f < 2; ++f) {
            int finger = scene_.finger_geom[f];
            if ((con.geom1 == finger && m->geom_bodyid[con.geom2] == body) ||
                (con.geom2 == finger && m->geom_bodyid[con.geom1] == body))
                touch[f] = true;
        }
    }
    return touch[0] && touch[1];
}

double Env::joint_position(const SceneBody& body) const { return data_->qpos[body.qpos]; }

}  // namespace interp::sim
