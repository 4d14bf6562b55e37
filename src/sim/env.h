// The mutable half of a simulation: mjData for one Scene, and the arm's end-effector controller.
//
// Control runs at 20 Hz, LIBERO's rate: each step takes a 4-D command (Δx, Δy, Δz of the tool
// centre point in metres, clipped to ±kMaxStep, and a gripper command in [-1, 1], -1 open,
// +1 close), moves the end-effector target by it (kept inside the workspace box and within 5 cm of
// the tool, so that an arm blocked by furniture does not wind up), turns the target
// into joint-servo set points by damped least squares on mj_jacSite (the gripper kept pointing
// down, the redundant DoF pulled toward the home posture), and advances the physics 5 steps of
// 10 ms. The arm's weight is compensated, as a real Panda's controller does. (LIBERO steps 2 ms;
// 10 ms with MuJoCo's soft contacts keeps grasps stable here at 4-5× the speed, see bench/sim.)
#pragma once

#include <array>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "src/sim/scene.h"

namespace interp::sim {

inline constexpr double kControlHz = 20.0;
inline constexpr int kPhysicsStepsPerControl = 5;  // of the scene's 10 ms timestep
inline constexpr double kMaxStep = 0.02;           // m per control step (40 cm/s)
// How far the target may run ahead of the tool (m, per axis). An arm blocked by furniture would
// otherwise pile commands up into a target far from where it is, the IK would follow it into
// another arm configuration, and once free the arm would swing through the furniture to get
// there (a policy pushing against the shelf flipped the arm over it, 1.26 m above the table).
inline constexpr double kMaxLead = 0.05;
inline constexpr double kWorkspaceLow[3] = {0.22, -0.42, 0.005};   // m, tool centre point
inline constexpr double kWorkspaceHigh[3] = {0.80, 0.42, 0.45};
// The range the tool centre point's target height above the table is kept in (m; a tool driven hard upwards
// overshoots the ceiling by centimetres): the AAT threshold h_th is its midpoint.
inline constexpr double kReachLow = kWorkspaceLow[2], kReachHigh = kWorkspaceHigh[2];

struct Action {
    double dx = 0, dy = 0, dz = 0;  // m per step
    double gripper = -1;            // -1 open ... +1 close (squeeze force 20 N per finger at 1)
};

struct Box {
    std::array<double, 3> lo{}, hi{};
    double centre(int axis) const { return 0.5 * (lo[axis] + hi[axis]); }
};

struct ObjectPose {
    std::string name;
    std::array<double, 3> pos{};
    std::array<double, 4> quat{};  // w x y z
};

struct Observation {
    int step = 0;                       // control steps since reset
    std::array<double, 3> ee_pos{};     // m, tool centre point (between the fingertips)
    std::array<double, 3> ee_vel{};     // m/s, over the last control step
    double gripper_opening = 0;         // m between the fingers (0 ... 0.08)
    double ee_height = 0;               // m above the table top
    double speed_cm_s = 0;              // |ee_vel| in cm/s
    std::vector<ObjectPose> objects;    // every movable body of the scene
};

class Env {
public:
    explicit Env(const Scene& scene);
    ~Env();
    Env(const Env&) = delete;
    Env& operator=(const Env&) = delete;

    // Back to the home posture with the gripper open and every object at its scene-file pose.
    void reset();
    // Places a movable object standing on the table (or on `support_z`) at (x, y) turned by
    // `yaw` radians; sets a slide joint's position (a drawer, in m).
    void place(const SceneBody& body, double x, double y, double yaw, double support_z = 0);
    void set_joint(const SceneBody& body, double position);
    // Lets objects come to rest for `seconds` with the arm held still (after placing them).
    void settle(double seconds = 0.3);

    // One 20 Hz control step.
    void step(const Action& action);

    Observation observe() const;
    int steps() const { return steps_; }
    const Scene& scene() const { return scene_; }
    const mjData* data() const { return data_; }
    mjData* data() { return data_; }

    // World-frame bounding box of a body's collision geoms (m).
    Box box(int body) const;
    // True when both fingers touch the body (it is being grasped).
    bool held(int body) const;
    double joint_position(const SceneBody& body) const;
    std::array<double, 3> ee_pos() const;
    std::array<double, 3> ee_target() const { return target_; }

private:
    void solve_ik();
    // `n` physics steps with gravity compensation on the arm (its bias forces applied).
    void physics_steps(int n);

    const Scene& scene_;
    mjData* data_ = nullptr;
    mjData* scratch_ = nullptr;                    // kinematics-only copy for the IK
    std::vector<double> jacobian_;                 // 6 × nv: mj_jacSite's position and rotation rows
    std::array<double, kArmJoints> q_cmd_{};       // servo set points (rad)
    std::array<double, 3> target_{};               // tool-centre target (m)
    std::array<double, 4> down_quat_{};            // the grip site's orientation at home
    std::array<double, 3> last_ee_{}, ee_vel_{};
    int steps_ = 0;
};

// The home posture (rad): the gripper pointing down 0.43 m above the table in front of the base.
// The IK pulls the arm's redundant degree of freedom toward it.
inline constexpr double kHomePosture[kArmJoints] = {0, -0.5, 0, -2.3, 0, 1.8, 0.785};
// Where every episode starts (rad): the same arm lowered to put the tool 0.20 m above the table,
// 0.40 m in front of the base. Height steering aims at c* = 2·h0 (CTRL-STEER), which must stay
// inside the reachable range (kReachHigh) and above the unsteered trajectories; from home, 2·h0
// would be out of reach.
inline constexpr double kStartPosture[kArmJoints] = {0, -0.2250, 0, -2.6943, 0, 2.4692, 0.785};

}  // namespace interp::sim
