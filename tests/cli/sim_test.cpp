// interp sim through the binary: the table and JSON, frames with a contact sheet, recorded
// demonstrations, one-line errors for bad suites, tasks and files (exit 1), and bad usage (exit 2).
#include <doctest/doctest.h>

#include <sstream>

#include <nlohmann/json.hpp>
#include <stb_image.h>

#include "helpers.h"

using test::run_interp;

TEST_CASE("cli.sim: --json prints per-task success and mean episode length") {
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

    auto table = run_interp("sim --suite goal --task 0 --seed 1");
    REQUIRE(table.status == 0);
    CHECK(table.out.find("open_drawer") != std::string::npos);
    CHECK(table.out.find("1/1") != std::string::npos);
    auto random = run_interp("sim --suite goal --task 0 --episodes 2 --policy random --json");
    REQUIRE(random.status == 0);
    CHECK(nlohmann::json::parse(random.out)["success_rate"] == 0.0);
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
    CHECK(many.err.rfind("--frames: records one episode: give --task and --seed\n", 0) == 0);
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
    CHECK(policy.err.rfind("--policy: 'clever': expected expert or random\n", 0) == 0);
    CHECK(policy.out.empty());
    auto both = run_interp("sim --suite goal --expert --policy random");
    CHECK(both.status == 2);
    CHECK(both.err.rfind("--expert: contradicts --policy random\n", 0) == 0);
    auto size = run_interp("sim --suite goal --task 0 --seed 0 --size 320");
    CHECK(size.status == 2);
    CHECK(size.err.rfind("--size: '320' is not WIDTHxHEIGHT", 0) == 0);
    CHECK(size.out.empty());
}
