// The offscreen camera renders the scene (OSMesa, no display needed).
#include <doctest/doctest.h>

#include "src/sim/camera.h"
#include "src/sim/suite.h"

using namespace interp::sim;

namespace {

double variance(const Image& im) {
    double sum = 0, sq = 0;
    for (uint8_t v : im.rgb) sum += v, sq += double(v) * v;
    double n = static_cast<double>(im.rgb.size());
    return sq / n - (sum / n) * (sum / n);
}

}  // namespace

TEST_CASE("sim.camera: frames have the asked size, show a varied scene, and follow the state") {
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    Camera camera(*suite.scene, 160, 120);
    Image a = camera.render(env, "front");
    CHECK(a.width == 160);
    CHECK(a.height == 120);
    REQUIRE(a.rgb.size() == 160 * 120 * 3);
    CHECK(variance(a) > 100);
    Action down;
    down.dz = -0.02;
    for (int i = 0; i < 15; ++i) env.step(down);
    Image b = camera.render(env, "front");
    size_t changed = 0;
    for (size_t i = 0; i < a.rgb.size(); ++i) changed += a.rgb[i] != b.rgb[i];
    CHECK(changed > 300);  // the arm moved
    CHECK(variance(camera.render(env, "top")) > 100);
    CHECK_THROWS_WITH(camera.render(env, "ceiling"), doctest::Contains("no camera 'ceiling'"));
}

TEST_CASE("sim.camera: a frame larger than the scene's offscreen buffer is refused") {
    Suite suite = Suite::named("goal");
    CHECK_THROWS_WITH(Camera(*suite.scene, 4000, 3000), doctest::Contains("does not fit the offscreen buffer"));
}
