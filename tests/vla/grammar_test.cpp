// The action grammar's soft labels and the command their probabilities mean, and the
// observation encoding's layout checks.
#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "helpers.h"
#include "src/sim/expert.h"
#include "src/sim/suite.h"
#include "src/vla/grammar.h"
#include "src/vla/observation.h"

using namespace interp;
using namespace interp::vla;

TEST_CASE("vla grammar: the expectation over an action's soft labels gives the action back") {
    const sim::ExpertParams expert;
    const Grammar g = Grammar::standard(expert.fast, expert.slow);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> move(-expert.fast, expert.fast), grip(-1, 1);
    for (int i = 0; i < 200; ++i) {
        sim::Action a{move(rng), move(rng), move(rng), grip(rng)};
        if (i % 4 == 0) a.dx = a.dy = 0;     // one axis moving
        if (i % 7 == 0) a = {0, 0, 0, 1};    // holding still, gripper closed
        const std::vector<SlotLabel> labels = action_labels(g, a);
        REQUIRE(labels.size() == g.slots.size());
        for (const SlotLabel& l : labels) {
            double sum = 0;
            for (double p : l) {
                CHECK(p >= 0);
                sum += p;
            }
            CHECK(sum == doctest::Approx(1).epsilon(1e-12));
        }
        const sim::Action back = action_from_probabilities(g, labels);
        CHECK(back.dx == doctest::Approx(a.dx).epsilon(1e-12));
        CHECK(back.dy == doctest::Approx(a.dy).epsilon(1e-12));
        CHECK(back.dz == doctest::Approx(a.dz).epsilon(1e-12));
        CHECK(back.gripper == doctest::Approx(a.gripper).epsilon(1e-12));
    }
}

TEST_CASE("vla grammar: labels by hand, the fed word, and the config round trip") {
    const Grammar g = Grammar::standard(0.012, 0.004);
    // Up at 8 mm per step: half fast (v = 8 mm), so z is all "up" and the others "hold".
    const std::vector<SlotLabel> l = action_labels(g, {0.0, -0.004, 0.008, 1.0});
    CHECK(l[0] == SlotLabel{1.0, 0.0, 0.0});  // z: up down hold
    CHECK(l[1] == SlotLabel{0.0, 0.0, 1.0});  // x
    CHECK(l[2][1] == doctest::Approx(0.5));   // y: right, half of v
    CHECK(l[2][2] == doctest::Approx(0.5));
    CHECK(l[3][0] == doctest::Approx(0.5));   // speed: fast slow
    CHECK(l[4] == SlotLabel{0.0, 1.0});       // gripper: open close
    CHECK(label_word(l[0]) == 0);
    CHECK(label_word({0.5, 0.0, 0.5}) == 0);  // the first of equals
    const Grammar back = Grammar::from_json(nlohmann::json::parse(g.to_json().dump()), "config.json: grammar");
    CHECK(back.to_json() == g.to_json());
    CHECK(test::error_of([] { Grammar::from_json(nlohmann::json::parse(R"({"separator": "act:", "slots": []})"), "c.json: grammar"); }) ==
          "c.json: grammar.slots: no slot 'z'");
}

TEST_CASE("vla observation: the layout covers the suites' objects, and another suite's scene is refused") {
    const sim::Suite goal = sim::Suite::named("goal"), object = sim::Suite::named("object");
    const ObservationLayout layout = layout_for({goal.scene.get()});
    CHECK(layout.slots == 6);  // the robot and the drawer, two cubes, plate, bowl
    CHECK(layout.dim() == 1 + 5 + kValues);
    CHECK_NOTHROW(layout_check(layout, *goal.scene, "m/config.json"));
    const std::string e = test::error_of([&] { layout_check(layout, *object.scene, "m/config.json"); });
    CHECK(e.find("m/config.json: the observation layout has no object 'basket'") == 0);
    const ObservationLayout back =
        ObservationLayout::from_json(nlohmann::json::parse(layout.to_json().dump()), "config.json: observation");
    CHECK(back.objects == layout.objects);
    CHECK(back.slots == layout.slots);
    nlohmann::json bad = layout.to_json();
    bad["dim"] = 3;
    CHECK(test::error_of([&] { ObservationLayout::from_json(bad, "c.json: observation"); })
              .find("c.json: observation.dim: expected 18") == 0);

    // The encoding: the robot's one-hot, an object's identity and its position relative to the tool.
    sim::Env env(*goal.scene);
    sim::task_reset(goal.tasks[2], goal, env, 1000);
    const sim::Observation o = env.observe();
    std::vector<float> v(static_cast<size_t>(layout.slots * layout.dim()), -7.0f);
    encode_observation(layout, o, {}, v.data());
    CHECK(v[0] == 1.0f);
    const int64_t D = layout.dim(), first_value = D - kValues;
    for (size_t k = 0; k < o.objects.size(); ++k) {
        const float* slot = v.data() + (k + 1) * D;
        CHECK(slot[1 + k] == 1.0f);  // objects in scene order, the layout made from this scene
        CHECK(slot[first_value] == doctest::Approx(10 * (o.objects[k].pos[0] - o.ee_pos[0])).epsilon(1e-5));
    }
}
