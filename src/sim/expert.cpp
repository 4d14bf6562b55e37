// The scripted expert's planner and waypoint follower.
#include "src/sim/expert.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"

namespace interp::sim {

namespace {

constexpr double kCeilingClearance = 0.27;  // m from the tool centre to the top of the wrist, plus 1 cm
constexpr double kNear = 0.05;              // m: the "near an object" band where the expert slows

// Height of the first surface above (x, y, z), or +inf; `exclude` is a body rays pass through.
double ceiling_above(const Env& env, double x, double y, double z, int exclude) {
    mjtNum from[3] = {x, y, z}, up[3] = {0, 0, 1};
    int geom = -1;
    mjtNum d = mj_ray(env.scene().model(), env.data(), from, up, kRayGroupsWithoutArm, 1, exclude, &geom);
    return d < 0 ? INFINITY : z + d;
}

// The point of container `c` to lower an object of footprint radius `r` into: the open spot of its
// floor closest to its centre (rays from above that land on the container itself, not on a lid).
std::array<double, 3> drop_point(const Env& env, int c, double r, int held) {
    Box box = env.box(c);
    std::array<double, 3> best{box.centre(0), box.centre(1), box.hi[2]};
    double best_d = INFINITY;
    const mjModel* m = env.scene().model();
    for (int i = 0; i <= 12; ++i)
        for (int k = 0; k <= 12; ++k) {
            double x = box.lo[0] + r + (box.hi[0] - box.lo[0] - 2 * r) * i / 12.0;
            double y = box.lo[1] + r + (box.hi[1] - box.lo[1] - 2 * r) * k / 12.0;
            // The object's whole footprint must reach the floor: its centre and four edges.
            bool open = true;
            double floor_z = -INFINITY;
            const double offsets[5][2] = {{0, 0}, {r, 0}, {-r, 0}, {0, r}, {0, -r}};
            for (const auto& o : offsets) {
                mjtNum from[3] = {x + o[0], y + o[1], 0.30}, down[3] = {0, 0, -1};
                int geom = -1;
                mjtNum d = mj_ray(m, env.data(), from, down, kRayGroupsWithoutArm, 1, held, &geom);
                if (d < 0 || m->geom_bodyid[geom] != c || 0.30 - d > box.lo[2] + 0.03) {
                    open = false;
                    break;
                }
                floor_z = std::max(floor_z, 0.30 - d);
            }
            double dist = std::hypot(x - box.centre(0), y - box.centre(1));
            if (open && dist < best_d) best_d = dist, best = {x, y, floor_z};
        }
    return best;
}

}  // namespace

// Rises or sinks to `height` where the arm is before moving sideways, so that it never cuts
// diagonally through a shelf on its way under it.
void Expert::change_altitude(const Env& env, double height, double gripper) {
    std::array<double, 3> here = env.ee_target();
    if (std::fabs(here[2] - height) > 0.01) plan_.push_back({{here[0], here[1], height}, gripper, false, 0});
}

Expert::Expert(const Task& task, ExpertParams params) : task_(task), params_(params), rng_(params.seed) {}

void Expert::plan_stage(const Env& env) {
    plan_.clear();
    next_ = 0;
    const Scene& scene = env.scene();
    const mjModel* m = scene.model();
    const Predicate& goal = task_.goal[stage_];
    const SceneBody& subject = scene.body(goal.subject, "expert");
    double offset = params_.height_offset;
    auto carry_height = [&](double x, double y, double floor, int exclude) {
        return std::min(params_.transport, ceiling_above(env, x, y, floor + 0.01, exclude) - kCeilingClearance) + offset;
    };

    if (goal.kind == PredicateKind::Open || goal.kind == PredicateKind::Closed) {
        int handle = mj_name2id(m, mjOBJ_GEOM, (goal.subject + "_handle").c_str());
        if (handle < 0) fail(scene.path(), ": drawer '", goal.subject, "' has no geom '", goal.subject, "_handle'");
        const double* hp = env.data()->geom_xpos + 3 * handle;
        double axis[3];  // the direction the drawer opens, in the world
        mju_rotVecMat(axis, m->jnt_axis + 3 * subject.joint, env.data()->xmat + 9 * subject.body);
        double q = env.joint_position(subject), hi = m->jnt_range[2 * subject.joint + 1];
        bool open = goal.kind == PredicateKind::Open;
        double side = open ? -0.024 : 0.024;                 // behind the handle to pull, in front to push
        double travel = open ? hi - q + 0.005 : -(q + 0.01);
        std::array<double, 3> start{hp[0] + side * axis[0], hp[1] + side * axis[1], hp[2]};
        std::array<double, 3> end{start[0] + travel * axis[0], start[1] + travel * axis[1], hp[2]};
        double h = carry_height(start[0], start[1], hp[2], -1);
        change_altitude(env, h, 1);
        plan_.push_back({{start[0], start[1], h}, 1, false, 0});
        plan_.push_back({start, 1, true, 0});
        plan_.push_back({end, 1, true, 0});
        plan_.push_back({{end[0], end[1], h}, 1, true, 0});
        return;
    }

    // Pick the subject.
    Box o = env.box(subject.body);
    double grasp_z = std::clamp(o.centre(2), o.lo[2] + 0.012, o.lo[2] + 0.035);
    grasp_offset_ = grasp_z - o.lo[2];
    double h_pick = carry_height(o.centre(0), o.centre(1), o.hi[2], subject.body);
    std::array<double, 3> drop{};
    double h_place = h_pick;
    if (goal.kind == PredicateKind::On || goal.kind == PredicateKind::In) {
        const SceneBody& target = scene.body(goal.target, "expert");
        // Room the object needs on a container's floor: 3/4 of its half-diagonal, since walls
        // square it up as it goes down.
        double radius = 0.375 * std::hypot(o.hi[0] - o.lo[0], o.hi[1] - o.lo[1]);
        if (goal.kind == PredicateKind::On) {
            Box t = env.box(target.body);
            drop = {t.centre(0), t.centre(1), t.hi[2] + grasp_offset_ + 0.012};
        } else {
            drop = drop_point(env, target.body, radius, subject.body);
            drop[2] += grasp_offset_ + 0.015;
        }
        h_place = carry_height(drop[0], drop[1], drop[2] - grasp_offset_, subject.body);
    }
    double h_carry = std::min(h_pick, h_place);
    change_altitude(env, h_pick, -1);
    plan_.push_back({{o.centre(0), o.centre(1), h_pick}, -1, false, 0});
    plan_.push_back({{o.centre(0), o.centre(1), grasp_z}, -1, true, 0});
    plan_.push_back({{o.centre(0), o.centre(1), grasp_z}, 1, false, 8});
    plan_.push_back({{o.centre(0), o.centre(1), h_carry}, 1, true, 0, true});
    if (goal.kind == PredicateKind::Lifted) return;
    plan_.push_back({{drop[0], drop[1], h_carry}, 1, false, 0});
    plan_.push_back({drop, 1, true, 0});
    plan_.push_back({drop, -1, false, 6});
    plan_.push_back({{drop[0], drop[1], h_carry}, -1, true, 0});
}

Action Expert::act(const Env& env) {
    Action a;
    a.gripper = gripper_;
    while (stage_ < task_.goal.size()) {
        if (plan_.empty() || next_ >= plan_.size()) {
            if (!plan_.empty()) {  // the stage's plan is done
                ++stage_;
                plan_.clear();
                continue;
            }
            plan_stage(env);
            from_ = env.ee_target();
        }
        const Waypoint& w = plan_[next_];
        if (w.needs_grasp && from_ == env.ee_target() && regrasps_ < 3 &&
            !env.held(env.scene().body(task_.goal[stage_].subject, "expert").body)) {
            ++regrasps_;  // missed it (or it slipped): open, rise and try again from where it lies now
            plan_stage(env);
            from_ = env.ee_target();
            continue;
        }
        std::array<double, 3> target = env.ee_target(), ee = env.ee_pos();
        double delta[3], dist = 0, from_dist = 0;
        for (int i = 0; i < 3; ++i) {
            delta[i] = w.at[i] - target[i];
            dist += delta[i] * delta[i];
            from_dist += (target[i] - from_[i]) * (target[i] - from_[i]);
        }
        dist = std::sqrt(dist), from_dist = std::sqrt(from_dist);
        gripper_ = w.gripper;
        a.gripper = gripper_;
        // Noise keeps the target off the waypoint by about its size: count that as there.
        if (dist > 1e-4 + 3 * params_.noise) {
            double step = (w.careful && (dist < kNear || from_dist < kNear)) ? params_.slow : params_.fast;
            double scale = std::min(1.0, step / dist);
            a.dx = delta[0] * scale, a.dy = delta[1] * scale, a.dz = delta[2] * scale;
            break;
        }
        // The target is there; wait for the arm (or give up on it after a second: it is blocked).
        double lag = std::sqrt((ee[0] - target[0]) * (ee[0] - target[0]) + (ee[1] - target[1]) * (ee[1] - target[1]) +
                               (ee[2] - target[2]) * (ee[2] - target[2]));
        if (lag > 0.008 && stuck_ < 20) {
            ++stuck_;
            break;
        }
        if (dwelt_ < w.dwell) {
            ++dwelt_;
            break;
        }
        stuck_ = dwelt_ = 0;
        from_ = target;
        ++next_;
    }
    clean_ = a;
    if (params_.noise > 0) {
        std::normal_distribution<double> noise(0.0, params_.noise);
        a.dx += noise(rng_), a.dy += noise(rng_), a.dz += noise(rng_);
    }
    return a;
}

Action RandomPolicy::act() {
    std::uniform_real_distribution<double> move(-kMaxStep, kMaxStep);
    Action a;
    a.dx = move(rng_), a.dy = move(rng_), a.dz = move(rng_);
    a.gripper = std::uniform_int_distribution<int>(0, 1)(rng_) ? 1.0 : -1.0;
    return a;
}

}  // namespace interp::sim
