// Suite files, seeded layouts and each success predicate on constructed states (both outcomes).
#include <doctest/doctest.h>

#include <cmath>
#include <set>

#include "helpers.h"
#include "src/sim/suite.h"

using namespace interp::sim;

namespace {

Predicate make(PredicateKind kind, const std::string& subject, const std::string& target = "") {
    Predicate p;
    p.kind = kind, p.subject = subject, p.target = target;
    return p;
}

// Clears the table's middle so that constructed states do not collide with the default layout.
void clear_table(Env& env) {
    env.reset();
    const Scene& s = env.scene();
    env.place(s.body("plate", "test"), 0.34, 0.15, 0);
    env.place(s.body("bowl", "test"), 0.34, -0.10, 0);
    env.place(s.body("red_cube", "test"), 0.50, 0.08, 0);
    env.place(s.body("blue_cube", "test"), 0.50, -0.05, 0);
}

double top_of(const Env& env, const std::string& name) { return env.box(env.scene().body(name, "test").body).hi[2]; }

}  // namespace

TEST_CASE("sim.suites: the four shipped suites load, each with at least 5 tasks, distinct names and instructions") {
    for (const std::string& name : Suite::names()) {
        Suite s = Suite::named(name);
        CHECK(s.name == name);
        CHECK(s.tasks.size() >= 5);
        CHECK(s.eval_seeds == 50);
        std::set<std::string> names, instructions;
        for (const Task& t : s.tasks) {
            CHECK(!t.instruction.empty());
            CHECK(!t.goal.empty());
            names.insert(t.name);
            instructions.insert(t.instruction);
        }
        CHECK(names.size() == s.tasks.size());
        CHECK(instructions.size() == s.tasks.size());
    }
    CHECK(Suite::named("long").tasks[0].goal.size() == 2);  // two-stage
}

TEST_CASE("sim.predicates: on, in, open, closed, lifted hold exactly when their state does") {
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    const Scene& s = *suite.scene;

    SUBCASE("on") {
        clear_table(env);
        Predicate on = make(PredicateKind::On, "red_cube", "plate");
        CHECK_FALSE(predicate_holds(on, env));                           // on the table beside it
        env.place(s.body("red_cube", "t"), 0.34, 0.15, 0.3, top_of(env, "plate"));
        CHECK(predicate_holds(on, env));                                 // resting on it
        env.place(s.body("red_cube", "t"), 0.34, 0.15, 0.3, top_of(env, "plate") + 0.05);
        CHECK_FALSE(predicate_holds(on, env));                           // hovering 5 cm above
        env.place(s.body("red_cube", "t"), 0.34 + 0.073, 0.15, 0.0, top_of(env, "plate"));
        CHECK_FALSE(predicate_holds(on, env));                           // its centre past the rim
    }
    SUBCASE("in") {
        clear_table(env);
        Predicate in = make(PredicateKind::In, "red_cube", "bowl");
        CHECK_FALSE(predicate_holds(in, env));
        env.place(s.body("red_cube", "t"), 0.34, -0.10, 0.2, env.box(s.body("bowl", "t").body).lo[2] + 0.01);
        CHECK(predicate_holds(in, env));
        env.settle(0.5);
        CHECK(predicate_holds(in, env));                                 // still in once it has settled
        env.place(s.body("red_cube", "t"), 0.34, -0.10, 0.2, top_of(env, "bowl") + 0.02);
        CHECK_FALSE(predicate_holds(in, env));                           // above the rim
    }
    SUBCASE("open and closed") {
        clear_table(env);
        const SceneBody& drawer = s.body("drawer", "t");
        Predicate open = make(PredicateKind::Open, "drawer"), closed = make(PredicateKind::Closed, "drawer");
        env.set_joint(drawer, 0.0);
        CHECK(predicate_holds(closed, env));
        CHECK_FALSE(predicate_holds(open, env));
        env.set_joint(drawer, 0.05);
        CHECK_FALSE(predicate_holds(closed, env));
        CHECK_FALSE(predicate_holds(open, env));
        env.set_joint(drawer, 0.12);
        CHECK(predicate_holds(open, env));
        CHECK_FALSE(predicate_holds(closed, env));
    }
    SUBCASE("lifted") {
        clear_table(env);
        Predicate lifted = make(PredicateKind::Lifted, "blue_cube");
        CHECK_FALSE(predicate_holds(lifted, env));
        env.place(s.body("blue_cube", "t"), 0.50, -0.05, 0, 0.09);
        CHECK_FALSE(predicate_holds(lifted, env));                       // 9 cm: not yet
        env.place(s.body("blue_cube", "t"), 0.50, -0.05, 0, 0.11);
        CHECK(predicate_holds(lifted, env));
    }
    SUBCASE("an object in the closed gripper is not on anything") {
        clear_table(env);
        env.place(s.body("red_cube", "t"), 0.34, 0.15, 0.0, top_of(env, "plate"));
        Predicate on = make(PredicateKind::On, "red_cube", "plate");
        REQUIRE(predicate_holds(on, env));
        // Bring the open hand over the cube, lower it around it, then squeeze.
        auto go = [&](double x, double y, double z) {
            for (int i = 0; i < 60; ++i) {
                Action a;
                a.dx = x - env.ee_target()[0], a.dy = y - env.ee_target()[1], a.dz = z - env.ee_target()[2];
                env.step(a);
            }
        };
        go(0.34, 0.15, 0.15);
        go(0.34, 0.15, top_of(env, "plate") + 0.02);
        Action squeeze;
        squeeze.gripper = 1;
        for (int i = 0; i < 10; ++i) env.step(squeeze);
        CHECK(env.held(s.body("red_cube", "t").body));
        CHECK_FALSE(predicate_holds(on, env));
    }
}

TEST_CASE("sim.layout: a seed fixes the layout — objects stand apart on their supports") {
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    const Task& task = suite.tasks[suite.task_index("red_cube_on_plate")];
    const SceneBody& red = suite.scene->body("red_cube", "t");
    auto red_xy = [&] { return std::make_pair(env.data()->xpos[3 * red.body], env.data()->xpos[3 * red.body + 1]); };
    task_reset(task, suite, env, 7);
    auto first = red_xy();
    task_reset(task, suite, env, 8);
    auto other = red_xy();
    task_reset(task, suite, env, 7);
    CHECK(red_xy() == first);
    CHECK(other != first);
    // Within its region, resting on the table, not tipped over.
    CHECK(first.first >= 0.46 - 1e-3);
    CHECK(first.first <= 0.56 + 1e-3);
    CHECK(std::fabs(env.box(red.body).lo[2]) < 0.003);
    // A cube laid out on the plate (spatial suite) stands on it.
    Suite spatial = Suite::named("spatial");
    Env env2(*spatial.scene);
    task_reset(spatial.tasks[spatial.task_index("cube_on_plate_to_bowl")], spatial, env2, 3);
    CHECK(predicate_holds(make(PredicateKind::On, "cube_1", "plate"), env2));
}

TEST_CASE("sim.layout: episodes start with the tool 0.20 m up, so 2·h0 is reachable — objects under the hand land on the table") {
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    Task task = suite.tasks[suite.task_index("red_cube_on_plate")];
    for (Placement& p : task.layout)
        if (p.object == "red_cube") p.x[0] = p.x[1] = 0.40, p.y[0] = p.y[1] = 0.0, p.yaw[0] = p.yaw[1] = 0.0;
    task_reset(task, suite, env, 0);
    const double h0 = env.observe().ee_height;
    CHECK(h0 == doctest::Approx(0.20).epsilon(0.01));
    CHECK(2 * h0 <= kReachHigh);
    // The cube's spot is right under the fingers: it must stand on the table, not ride on the hand.
    const SceneBody& red = suite.scene->body("red_cube", "t");
    CHECK(env.data()->xpos[3 * red.body] == doctest::Approx(0.40).epsilon(0.01));
    CHECK(std::fabs(env.box(red.body).lo[2]) < 0.003);
}

TEST_CASE("sim.errors: malformed scene and suite files get one clear error naming the file") {
    test::TempDir dir;
    auto suite_with = [&](const std::string& tasks, const std::string& extra = "") {
        std::string text = R"({"schema": "interp.suite/1", "suite": "mine", "scene": ")" + interp::sim::sim_assets_dir() +
                           R"(/goal.xml", "max_steps": 100, "eval_seeds": 5)" + extra + R"(, "tasks": )" + tasks + "}";
        test::write_file(dir / "suite.json", text);
        return test::error_of([&] { Suite::load((dir / "suite.json").string()); });
    };
    std::string path = (dir / "suite.json").string();
    CHECK(suite_with(R"([{"name": "t", "instruction": "i", "goal": [["on", "red_cube", "plate"]]}])") == "");
    CHECK(suite_with(R"([{"name": "t", "instruction": "i", "goal": [["under", "red_cube", "plate"]]}])") ==
          path + ": task 0 't': unknown predicate 'under' (on, in, open, closed, lifted)");
    CHECK(suite_with(R"([{"name": "t", "instruction": "i", "goal": [["on", "purple_cube", "plate"]]}])").find("no object 'purple_cube'") != std::string::npos);
    CHECK(suite_with(R"([{"name": "t", "instruction": "i", "goal": [["open", "red_cube"]]}])").find("needs a body on a slide joint") != std::string::npos);
    CHECK(suite_with(R"([{"name": "t", "instruction": "i", "goal": []}])") == path + ": task 0 't': 'goal' must be a non-empty list of predicates");
    CHECK(suite_with(R"([{"name": "t", "instruction": "i", "goal": [["lifted", "red_cube"]], "layout": {"red_cube": {"x": [0.5, 0.4], "y": [0, 0.1]}}}])")
              .find("'x' must be a range [low, high]") != std::string::npos);
    CHECK(suite_with(R"([{"name": "t", "goal": [["lifted", "red_cube"]]}])").find("'instruction' is missing") != std::string::npos);

    test::write_file(dir / "suite.json", R"({"schema": "interp.suite/2"})");
    CHECK(test::error_of([&] { Suite::load(path); }) == path + ": schema is 'interp.suite/2', expected 'interp.suite/1'");

    test::write_file(dir / "broken.xml", "<mujoco><worldbody><body name='x'><geom type='box' size='1 1'/></body></worldbody>");
    std::string broken = (dir / "broken.xml").string();
    std::string e = test::error_of([&] { Scene::load(broken); });
    CHECK(e.rfind(broken + ": not a valid MuJoCo scene: ", 0) == 0);
    CHECK(e.find('\n') == std::string::npos);

    test::write_file(dir / "no-arm.xml", "<mujoco><worldbody><geom type='plane' size='1 1 0.1'/></worldbody></mujoco>");
    CHECK(test::error_of([&] { Scene::load((dir / "no-arm.xml").string()); }) ==
          (dir / "no-arm.xml").string() + ": no arm joint 'joint1' (scenes include robot.xml, which defines the arm)");
    test::fs::copy_file(sim_assets_dir() + "/robot.xml", dir / "robot.xml");  // includes resolve beside the file
    test::write_file(dir / "fast.xml", "<mujoco><include file='robot.xml'/><option timestep='0.002'/></mujoco>");
    CHECK(test::error_of([&] { Scene::load((dir / "fast.xml").string()); }) ==
          (dir / "fast.xml").string() + ": timestep is 0.002 s; the 20 Hz controller steps 5 times per action, so it must be 0.01 s (as in robot.xml)");
    CHECK(test::error_of([&] { Suite::named("kitchen"); }) == "unknown suite 'kitchen' (spatial, object, goal, long; or --suite-file FILE)");
    CHECK(test::error_of([&] { Suite::named("goal").task_index("fly"); }).rfind("suite 'goal': no task 'fly' (0 open_drawer, 1 close_drawer", 0) == 0);
}
