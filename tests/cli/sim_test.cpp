// interp sim through the binary: the table and JSON, frames with a contact sheet, recorded
// demonstrations, one-line errors for bad suites, tasks and files (exit 1), and bad usage (exit 2).
#include <doctest/doctest.h>

#include <sstream>

#include <nlohmann/json.hpp>
#include <stb_image.h>

#include "helpers.h"

using test::run_interp;

TEST_CASE("cli.sim: --json prints per-task and per-suite success, episode length, tool height and speed") {
    auto r = run_interp("sim --suite goal --task red_cube_on_plate --expert --episodes 2 --json");
    REQUIRE(r.status == 0);
    auto j = nlohmann::json::parse(r.out);
    CHECK(j["suite"] == "goal");
    CHECK(j["success_rate"] == 1.0);
    REQUIRE(j["tasks"].size() == 1);
    CHECK(j["tasks"][0]["name"] == "red_cube_on_plate");
    CHECK(j["tasks"][0]["instruction"] == "put the red cube on the plate");
    CHECK(j["tasks"][0]["episodes"] == 2);
    CHECK(j["tasks"][0]["mean_steps"].get<double>() > 50);
    CHECK(j["tasks"][0]["mean_steps"].get<double>() < 300);
    // The tool starts 0.20 m up, goes down to the cube and carries it: heights in m, speed in cm/s.
    const auto& task = j["tasks"][0];
    CHECK(task["height_max"].get<double>() == doctest::Approx(0.20).epsilon(0.02));
    CHECK(task["height_p95"].get<double>() <= task["height_max"].get<double>());
    CHECK(task["height_mean"].get<double>() < task["height_p95"].get<double>());
    CHECK(task["height_mean"].get<double>() > 0.02);
    CHECK(task["speed_mean"].get<double>() > 2);
    CHECK(task["speed_mean"].get<double>() < 24);  // the expert's top speed
    for (const char* key : {"success_rate", "episodes", "mean_steps", "height_mean", "height_p95", "height_max", "speed_mean"}) {
        CAPTURE(key);
        CHECK(j[key] == task[key]);  // one task: the suite's figures are the task's
    }

    auto table = run_interp("sim --suite goal --task 0 --seed 1");
    REQUIRE(table.status == 0);
    CHECK(table.out.find("open_drawer") != std::string::npos);
    CHECK(table.out.find("1/1") != std::string::npos);
    CHECK(table.out.find("height mean/max") != std::string::npos);
    CHECK(table.out.find("tool height mean ") != std::string::npos);
    auto random = run_interp("sim --suite goal --task 0 --episodes 2 --policy random --json");
    REQUIRE(random.status == 0);
    const auto rj = nlohmann::json::parse(random.out);
    CHECK(rj["success_rate"] == 0.0);
    CHECK(rj["episodes"] == 2);
    CHECK(rj["mean_steps"] == 300);
    CHECK(rj["tasks"][0]["height_max"].get<double>() > 0);
    CHECK(rj["tasks"][0]["speed_mean"].get<double>() > 0);
}

TEST_CASE("cli.sim: --frames writes PNG frames and a contact sheet of one episode") {
    test::TempDir dir;
    auto r = run_interp("sim --suite goal --task 3 --seed 7 --expert --frames " + test::quote((dir / "frames").string()) +
                        " --frame-every 20 --size 160x120");
    REQUIRE(r.status == 0);
    int w = 0, h = 0, n = 0;
    unsigned char* px = stbi_load((dir / "frames" / "frame_0000.png").c_str(), &w, &h, &n, 3);
    REQUIRE(px != nullptr);
    CHECK(w == 160);
    CHECK(h == 120);
    stbi_image_free(px);
    CHECK(test::fs::exists(dir / "frames" / "contact_sheet.png"));
    int frames = 0;
    for (const auto& e : test::fs::directory_iterator(dir / "frames")) frames += e.path().filename().string().rfind("frame_", 0) == 0;
    CHECK(frames >= 5);
    auto many = run_interp("sim --suite goal --frames " + test::quote((dir / "x").string()));
    CHECK(many.status == 2);
    CHECK(test::usage_message(many.err).rfind("--frames: records one episode: give --task and --seed\n", 0) == 0);
    CHECK_FALSE(test::fs::exists(dir / "x"));
}

TEST_CASE("cli.sim: --record writes one JSON line per step with observation, instruction and action") {
    test::TempDir dir;
    auto r = run_interp("sim --suite goal --task lift_blue_cube --seed 0 --noise 0.001 --record " + test::quote((dir / "demo.jsonl").string()));
    REQUIRE(r.status == 0);
    std::istringstream lines(test::read_file(dir / "demo.jsonl"));
    std::string line;
    int n = 0;
    while (std::getline(lines, line)) {
        auto j = nlohmann::json::parse(line);
        CHECK(j["instruction"] == "pick up the blue cube");
        CHECK(j["action"].size() == 4);
        CHECK(j["observation"]["objects"].contains("blue_cube"));
        CHECK(j["step"] == n);
        ++n;
    }
    CHECK(n > 20);
}

TEST_CASE("cli.sim: unknown suites and tasks, and malformed suite files, get one line and exit 1 (bad input)") {
    test::TempDir dir;
    auto suite = run_interp("sim --suite kitchen");
    CHECK(suite.status == 1);
    CHECK(suite.err == "interp: unknown suite 'kitchen' (spatial, object, goal, long; or --suite-file FILE)\n");
    auto task = run_interp("sim --suite object --task fly");
    CHECK(task.status == 1);
    CHECK(task.err.rfind("interp: suite 'object': no task 'fly' (0 red_cube_in_basket", 0) == 0);
    CHECK(test::line_count(task.err) == 1);
    test::write_file(dir / "s.json", "{\"schema\": \"interp.suite/1\", \"suite\": \"x\", \"scene\": \"missing.xml\"}");
    auto file = run_interp("sim --suite-file " + test::quote((dir / "s.json").string()));
    CHECK(file.status == 1);
    CHECK(file.err.find("missing.xml: no such scene file") != std::string::npos);
    CHECK(test::line_count(file.err) == 1);
}

TEST_CASE("cli.sim: bad usage (a policy, a frame size, --frames over many episodes) exits 2 before any episode runs") {
    auto policy = run_interp("sim --suite goal --policy clever");
    CHECK(policy.status == 2);
    CHECK(test::usage_message(policy.err).rfind("--policy: 'clever' is no folder: give expert, random, a policy folder (models/minivla) or an OpenVLA checkpoint\n", 0) == 0);
    CHECK(policy.out.empty());
    auto both = run_interp("sim --suite goal --expert --policy random");
    CHECK(both.status == 2);
    CHECK(test::usage_message(both.err).rfind("--expert: contradicts --policy random\n", 0) == 0);
    auto size = run_interp("sim --suite goal --task 0 --seed 0 --size 320");
    CHECK(size.status == 2);
    CHECK(test::usage_message(size.err).rfind("--size: '320' is not WIDTHxHEIGHT", 0) == 0);
    CHECK(size.out.empty());
}
