// MuJoCo's warnings and errors reach the user through interp's path (stderr, interp::Error), and
// MuJoCo writes no MUJOCO_LOG.TXT.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <fcntl.h>
#include <unistd.h>

#include "helpers.h"
#include "src/core/error.h"
#include "src/sim/suite.h"

using namespace interp::sim;

namespace {

// Runs `fn` with stdout and stderr redirected to files, and the working directory set to `dir`;
// returns what was written to each.
std::pair<std::string, std::string> captured(const test::fs::path& dir, const std::function<void()>& fn) {
    const test::fs::path out = dir / "stdout.txt", err = dir / "stderr.txt", cwd = test::fs::current_path();
    std::fflush(stdout);
    std::fflush(stderr);
    const int saved_out = dup(1), saved_err = dup(2);
    const int out_fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err_fd = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    REQUIRE(out_fd >= 0);
    REQUIRE(err_fd >= 0);
    dup2(out_fd, 1);
    dup2(err_fd, 2);
    close(out_fd);
    close(err_fd);
    test::fs::current_path(dir);
    std::string exception;
    try {
        fn();
    } catch (const std::exception& e) {
        exception = e.what();
    }
    test::fs::current_path(cwd);
    std::fflush(stdout);
    std::fflush(stderr);
    dup2(saved_out, 1);
    dup2(saved_err, 2);
    close(saved_out);
    close(saved_err);
    REQUIRE_MESSAGE(exception.empty(), exception);
    return {test::read_file(out), test::read_file(err)};
}

}  // namespace

TEST_CASE("sim.mujoco: an unstable simulation's warning reaches stderr as an interp warning, with no MUJOCO_LOG.TXT") {
    test::TempDir dir;
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    const auto [out, err] = captured(dir.path(), [&] {
        env.data()->qvel[suite.scene->arm_dof[0]] = NAN;  // MuJoCo warns, and resets the state
        env.step(Action{});
    });
    CHECK(err.find("interp: warning: MuJoCo: Nan, Inf or huge value in QVEL at DOF 0") != std::string::npos);
    CHECK(test::line_count(err) == 1);
    CHECK(out.find("WARNING") == std::string::npos);
    CHECK_FALSE(test::fs::exists(dir / "MUJOCO_LOG.TXT"));
    CHECK(std::isfinite(env.data()->qvel[suite.scene->arm_dof[0]]));
}

TEST_CASE("sim.mujoco: a MuJoCo error throws interp::Error instead of ending the process") {
    test::TempDir dir;
    Suite suite = Suite::named("goal");
    Env env(*suite.scene);
    std::string message;
    captured(dir.path(), [&] { message = test::error_of([&] { mj_stackAlloc(env.data(), env.data()->nstack + 1); }); });
    CHECK(message.rfind("MuJoCo: ", 0) == 0);
    CHECK(message.find("Stack overflow") != std::string::npos);
    CHECK_FALSE(test::fs::exists(dir / "MUJOCO_LOG.TXT"));
}
