// The end-effector controller: it follows commands through the joints, stays in its workspace,
// and the gripper opens and closes.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

#include "src/sim/suite.h"

using namespace interp::sim;

namespace {

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// Drives the target toward `goal` at up to 1 cm per step, then waits; returns the final tracking error.
double drive(Env& env, std::array<double, 3> goal, int steps = 80) {
    for (int i = 0; i < steps; ++i) {
        std::array<double, 3> t = env.ee_target();
        Action a;
        a.dx = std::clamp(goal[0] - t[0], -0.01, 0.01);
        a.dy = std::clamp(goal[1] - t[1], -0.01, 0.01);
        a.dz = std::clamp(goal[2] - t[2], -0.01, 0.01);
        env.step(a);
    }
    return distance(env.ee_pos(), env.ee_target());
}

}  // namespace

TEST_CASE("sim.env: the tool centre point follows 4-D commands across the workspace to within 5 mm") {
    Suite suite = Suite::named("object");  // no fixtures in the way
    Env env(*suite.scene);
    env.settle();
    const std::array<double, 3> goals[] = {{0.5, 0.3, 0.30}, {0.7, -0.3, 0.25}, {0.3, 0.0, 0.40}, {0.6, 0.0, 0.35}};
    for (const auto& g : goals) {
        double error = drive(env, g);
        CHECK(distance(env.ee_target(), g) < 1e-9);
        CHECK(error < 0.005);
    }
    // The gripper keeps pointing down: the hand's z axis is the world's -z.
    const double* R = env.data()->site_xmat + 9 * suite.scene->grip_site;
    CHECK(R[8] < -0.99);
}

TEST_CASE("sim.env: commands are clipped to 2 cm per step and the target to the workspace box and near the tool") {
    Suite suite = Suite::named("object");
    Env env(*suite.scene);
    auto before = env.ee_target();
    Action big;
    big.dx = 1.0, big.dy = -1.0, big.dz = std::nan("");
    env.step(big);
    auto after = env.ee_target();
    CHECK(after[0] - before[0] == doctest::Approx(kMaxStep));
    CHECK(after[1] - before[1] == doctest::Approx(-kMaxStep));
    CHECK(after[2] == before[2]);  // NaN is no motion
    // Toward a corner the arm cannot reach: the target stops at the box and at most kMaxLead
    // ahead of the tool, so a blocked arm does not wind it up.
    for (int i = 0; i < 60; ++i) {
        env.step(big);
        const auto target = env.ee_target(), ee = env.ee_pos();
        for (int a = 0; a < 3; ++a) {
            CHECK(target[a] >= kWorkspaceLow[a]);
            CHECK(target[a] <= kWorkspaceHigh[a]);
        }
        CHECK(target[0] - ee[0] <= kMaxLead + kMaxStep);
        CHECK(ee[1] - target[1] <= kMaxLead + kMaxStep);
    }
    CHECK(env.ee_target()[1] == doctest::Approx(kWorkspaceLow[1]));
    CHECK(env.ee_target()[0] < kWorkspaceHigh[0]);  // held back by the lead: the arm lags there
}

TEST_CASE("sim.env: the gripper opens to 8 cm and closes, speed is in cm/s, height is above the table top") {
    Suite suite = Suite::named("object");
    Env env(*suite.scene);
    Action close;
    close.gripper = 1;
    for (int i = 0; i < 10; ++i) env.step(close);
    CHECK(env.observe().gripper_opening < 0.002);
    Action open;
    for (int i = 0; i < 10; ++i) env.step(open);
    CHECK(env.observe().gripper_opening == doctest::Approx(0.08).epsilon(0.02));
    Action down;
    down.dz = -0.01;  // 1 cm per 50 ms step: 20 cm/s once it moves steadily
    for (int i = 0; i < 10; ++i) env.step(down);
    Observation o = env.observe();
    CHECK(o.speed_cm_s == doctest::Approx(20.0).epsilon(0.1));
    // Height is measured from the table's top face as the scene defines it, not from z = 0.
    const mjModel* m = suite.scene->model();
    const int top = mj_name2id(m, mjOBJ_GEOM, "table_top");
    REQUIRE(top >= 0);
    CHECK(o.ee_height == doctest::Approx(o.ee_pos[2] - (m->geom_pos[3 * top + 2] + m->geom_size[3 * top + 2])));
    CHECK(o.objects.size() == 8);  // seven objects and the basket
}
