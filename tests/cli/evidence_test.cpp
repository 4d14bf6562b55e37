// interp evidence through the binary: the file holds every step's activations beside the
// phrase, command, height and speed, and per neuron a distribution, correlations and top steps
// that follow from those steps; the same file for any --threads and under mpirun; a set for
// another model or training seeds are one line.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

#include <stb_image.h>

#include <nlohmann/json.hpp>

#include "helpers.h"
#include "interp/motion-fixture.h"
#include "vla/policy-fixture.h"

using test::quote;
using test::run_interp;
using json = nlohmann::json;

TEST_CASE("cli.evidence: every step's activations, and per neuron a histogram, correlations and top steps that follow from them") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), out = (tmp / "e.json").string();
    test::write_neuron_set(set, policy, {{0, 3}, {1, 10}, {1, 40}});
    const std::string args = "evidence -q --policy " + quote(policy) + " --set " + quote(set) + " --suite goal --task 1 --seeds 0-1 --out ";
    auto r = run_interp(args + quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("2 episodes, ") != std::string::npos);
    const json e = json::parse(test::read_file(out));
    CHECK(e["schema"] == "interp.evidence/1");
    CHECK(e.contains("provenance"));
    REQUIRE(e["episodes"].size() == 2);
    REQUIRE(e["neurons"].size() == 3);
    size_t steps = 0;
    std::vector<double> first;  // neuron 0's activations over every step
    for (const auto& ep : e["episodes"]) {
        const size_t n = ep["height_m"].size();
        CHECK(n > 20);
        CHECK(ep["phrase"].size() == n);
        CHECK(ep["phrase"][0].size() == 5);  // z, x, y, speed, gripper
        CHECK(ep["command_m"].size() == n);
        CHECK(ep["activations"].size() == n);
        CHECK(ep["activations"][0].size() == 3);
        for (const auto& a : ep["activations"]) first.push_back(a[0]);
        steps += n;
    }
    const json& n0 = e["neurons"][0];
    CHECK(n0["layer"] == 0);
    CHECK(n0["index"] == 3);
    int64_t counted = 0;
    for (const auto& c : n0["histogram"]["counts"]) counted += c.get<int64_t>();
    CHECK(counted == static_cast<int64_t>(steps));
    CHECK(n0["max"].get<double>() == *std::max_element(first.begin(), first.end()));
    CHECK(n0["top_steps"][0]["activation"].get<double>() == n0["max"].get<double>());
    for (size_t k = 1; k < n0["top_steps"].size(); ++k)
        CHECK(n0["top_steps"][k - 1]["activation"].get<double>() >= n0["top_steps"][k]["activation"].get<double>());
    for (const char* key : {"command_x", "command_y", "command_z", "height", "speed"}) {
        CAPTURE(key);
        CHECK(std::abs(n0["correlation"][key].get<double>()) <= 1.0);
    }

    // The same file on one thread.
    r = run_interp(args + quote((tmp / "one.json").string()) + " --threads 1");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(test::content_of(tmp / "one.json") == test::content_of(out));
    if (test::mpi_available()) {
        r = test::run_interp_mpi(2, args + quote((tmp / "two.json").string()) + " --threads 1");
        REQUIRE_MESSAGE(r.status == 0, r.err);
        CHECK(test::content_of(tmp / "two.json") == test::content_of(out));
    }
}

TEST_CASE("cli.evidence: a set for another model, training seeds, or no neurons named is one line") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), other = (tmp / "other.json").string();
    test::write_neuron_set(other, policy, {{0, 3}}, "xxh3:0000000000000000");
    auto r = run_interp("evidence -q --policy " + quote(policy) + " --set " + quote(other) + " --out " + quote((tmp / "e.json").string()));
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("xxh3:0000000000000000") != std::string::npos);
    CHECK(!std::filesystem::exists(tmp / "e.json"));
    const std::string set = (tmp / "set.json").string();
    test::write_neuron_set(set, policy, {{0, 3}});
    r = run_interp("evidence -q --policy " + quote(policy) + " --set " + quote(set) + " --seeds 1000-1001 --out " + quote((tmp / "e.json").string()));
    CHECK(r.status == 1);
    CHECK(r.err.find("training seeds") != std::string::npos);
    r = run_interp("evidence -q --policy " + quote(policy) + " --out " + quote((tmp / "e.json").string()));
    CHECK(r.status == 2);
}

TEST_CASE("cli.evidence: the report gives each neuron the evidence covers a page with the scene at its top steps, and refuses evidence of another policy") {
    test::TempDir tmp;
    const std::string policy = test::tiny_policy(), set = (tmp / "set.json").string(), out = (tmp / "e.json").string();
    test::write_neuron_set(set, policy, {{0, 3}, {1, 10}});
    auto r = run_interp("evidence -q --policy " + quote(policy) + " --set " + quote(set) + " --suite goal --task 2 --seeds 0 --out " + quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string report = (tmp / "report").string();
    r = run_interp("report --model " + quote(policy) + " --set " + quote(set) + " --evidence " + quote(out) + " --out " + quote(report));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string html = test::read_file(tmp / "report" / "index.html");
    CHECK(html.find("<h2 id=\"evidence\">Neuron evidence</h2>") != std::string::npos);
    CHECK(html.find("<td><a href=\"neuron-L0-3.html\">L0:3</a></td>") != std::string::npos);  // the evidence table links its page
    CHECK(html.find("<a href=\"neuron-L1-10.html\">its evidence") != std::string::npos);     // and so does the card
    // Each neuron's own page: its card (top and bottom tokens), its figures, links to its neighbours.
    const std::string page = test::read_file(tmp / "report" / "neuron-L0-3.html");
    CHECK(page.find("<h1>layer 0 · neuron 3 ") != std::string::npos);
    CHECK(page.find("<div class=\"card\">") != std::string::npos);
    CHECK(page.find("pushes down most (logit)") != std::string::npos);
    CHECK(page.find("src=\"evidence-L0-3-episode.png\"") != std::string::npos);
    CHECK(page.find("<a href=\"neuron-L1-10.html\">next neuron</a>") != std::string::npos);
    CHECK(page.find("its evidence: activations") == std::string::npos);  // no link to itself
    CHECK(test::read_file(tmp / "report" / "neuron-L1-10.html").find("<a href=\"neuron-L0-3.html\">previous neuron</a>") != std::string::npos);
    CHECK(html.find("pushes down most (logit)") != std::string::npos);  // and shows its bottom tokens
    for (const char* png : {"evidence-L0-3-episode.png", "evidence-L0-3-histogram.png", "evidence-L1-10-histogram.png"}) {
        CAPTURE(png);
        int w = 0, h = 0;
        CHECK(test::png_pixel_variance((tmp / "report" / png).string(), w, h) > 0);
    }
    CHECK(html.find("filter --auto uses purity and cosine only") != std::string::npos);
    // In a real browser: the report and a neuron's page render.
    if (test::run("command -v chromium").status == 0) {
        for (const char* file : {"index.html", "neuron-L0-3.html"}) {
            CAPTURE(file);
            const auto shot = tmp / "shot.png";
            const auto s = test::run(test::quote(INTERP_TESTS_DIR "/../scripts/screenshot.sh") + " " +
                                     test::quote((tmp / "report" / file).string()) + " " + test::quote(shot.string()) + " 1200x3000");
            REQUIRE_MESSAGE(s.status == 0, s.err);
            int w = 0, h = 0;
            CHECK(test::png_pixel_variance(shot.string(), w, h) > 100.0);
        }
    } else {
        MESSAGE("chromium is not installed: the pages were not looked at in a browser");
    }

    // The scene beside each neuron's top steps: the episode run again to that step renders what
    // `interp sim --frames` renders there.
    const json ev = json::parse(test::read_file(out));
    const size_t top = ev["neurons"][0]["top_steps"][0]["step"];
    const std::string frame = "evidence-frame-0-" + std::to_string(top) + ".png";
    CHECK(page.find("<img class=\"frame\" src=\"" + frame + "\"") != std::string::npos);
    r = run_interp("sim --suite goal --task 2 --seed 0 --policy " + quote(policy) + " --frames " + quote((tmp / "sim").string()) +
                   " --frame-every 1");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    char sim_frame[32];
    std::snprintf(sim_frame, sizeof sim_frame, "frame_%04zu.png", top);
    const auto pixels = [](const test::fs::path& png) {
        int w = 0, h = 0, n = 0;
        unsigned char* px = stbi_load(png.c_str(), &w, &h, &n, 3);
        std::vector<unsigned char> out;
        if (px) out.assign(px, px + static_cast<size_t>(w) * h * 3), stbi_image_free(px);
        return out;
    };
    const auto shown = pixels(tmp / "report" / frame);
    CHECK(!shown.empty());
    CHECK(shown == pixels(tmp / "sim" / sim_frame));
    r = run_interp("report --model " + quote(policy) + " --set " + quote(set) + " --evidence " + quote(out) + " --step-frames 0 --out " +
                   quote((tmp / "no-frames").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK_FALSE(test::fs::exists(tmp / "no-frames" / frame));
    CHECK(test::read_file(tmp / "no-frames" / "neuron-L0-3.html").find("class=\"frame\"") == std::string::npos);

    // The report of the evidence file edited by `edit`, written as other.json, into tmp/FOLDER.
    using Json = nlohmann::ordered_json;
    const std::string other = (tmp / "other.json").string();
    const auto report_of_edited = [&](const std::function<void(nlohmann::ordered_json&)>& edit, const std::string& folder,
                                      const std::string& options = "") {
        Json e = Json::parse(test::read_file(out));
        edit(e);
        test::write_file(other, e.dump());
        return run_interp("report --model " + quote(policy) + " --set " + quote(set) + " --evidence " + quote(other) + options + " --out " +
                          quote((tmp / folder).string()));
    };
    // Evidence made with another policy.
    r = report_of_edited([](Json& e) { e["policy"]["fingerprint"] = "xxh3:0000000000000000"; }, "report2");
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("made with the policy xxh3:0000000000000000") != std::string::npos);
    // A damaged file: one line naming the field.
    r = report_of_edited([](Json& e) { e["episodes"][0]["height_m"].erase(0); }, "report3");
    CHECK(r.status == 1);
    CHECK(r.err.find(other + ": episodes[0]") != std::string::npos);
    r = report_of_edited([](Json& e) { e["neurons"][0]["histogram"]["counts"][0] = -5; }, "report3");
    CHECK(r.status == 1);
    CHECK(r.err.find(other + ": neurons[0].histogram.counts[0]: expected a count of steps, got -5") != std::string::npos);
    // A correlation with a series that never varied is undefined: null in the file, n/a on the page,
    // and no verdict on the word.
    r = report_of_edited(
        [](Json& e) {
            auto& n = e["neurons"][0];
            n["correlation"]["command_y"] = nullptr;
            n["axis"] = "y";
            n["axis_sign"] = 1;
            n["axis_correlation"] = nullptr;
        },
        "report5", " --step-frames 0");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string untold = test::read_file(tmp / "report5" / "neuron-L0-3.html");
    CHECK(untold.find(">n/a<") != std::string::npos);
    CHECK(untold.find("the command never varied along it: the evidence cannot tell") != std::string::npos);
    CHECK(test::read_file(tmp / "report5" / "index.html").find("For 1 more the command never varied along the word") != std::string::npos);
    // A top step the policy does not act as recorded: its frame would show another moment.
    r = report_of_edited([&](Json& e) { e["episodes"][0]["command_m"][top][2] = e["episodes"][0]["command_m"][top][2].get<double>() + 0.001; },
                         "report4");
    CHECK(r.status == 1);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("step " + std::to_string(top) + ": the policy acts otherwise than when the evidence was made") != std::string::npos);
    CHECK_FALSE(test::fs::exists(tmp / "report4"));
}

TEST_CASE("cli.evidence: a text model's evidence is every token of every line, with the contexts where each neuron is highest") {
    test::MotionFixture f;
    const std::string cand = (f.dir / "cand.json").string(), lines = (f.dir / "lines.txt").string(), out = (f.dir / "e.json").string();
    auto r = run_interp("match -q --cache " + quote(f.cache.string()) + " --model " + quote(f.model.string()) + " --concept motion --out " + quote(cand));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    test::write_file(lines, "move the arm up\r\n\nput the cube on the plate\nleft and right\n");
    r = run_interp("evidence " + quote(f.model.string()) + " --candidates " + quote(cand) + " --text-file " + quote(lines) +
                   " --top-steps 3 --out " + quote(out));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("3 lines; ") != std::string::npos);
    const json e = json::parse(test::read_file(out));
    CHECK(e["kind"] == "text");
    CHECK(e["lines"] == 3);
    REQUIRE(!e["neurons"].empty());
    const json& n = e["neurons"][0];
    REQUIRE(n["top_contexts"].size() == 3);
    CHECK(n["top_contexts"][0]["context"].get<std::string>().find("«") != std::string::npos);
    CHECK(n["top_contexts"][0]["activation"].get<double>() == n["max"].get<double>());
    int64_t counted = 0;
    for (const auto& c : n["histogram"]["counts"]) counted += c.get<int64_t>();
    CHECK(counted > 10);  // every token of the three lines, the BOS aside

    const std::string report = (f.dir / "report").string();
    r = run_interp("report --model " + quote(f.model.string()) + " --candidates " + quote(cand) + " --evidence " + quote(out) + " --out " + quote(report));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::string page = test::read_file(f.dir / "report" / ("neuron-L" + std::to_string(n["layer"].get<int>()) + "-" +
                                                                  std::to_string(n["index"].get<int>()) + ".html"));
    CHECK(page.find("where it is most active (the token in «»)") != std::string::npos);
    CHECK(page.find("r(command_x)") == std::string::npos);  // no episodes, no correlations

    test::write_file(lines, "\n\n");
    r = run_interp("evidence " + quote(f.model.string()) + " --candidates " + quote(cand) + " --text-file " + quote(lines) + " --out " + quote(out));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + lines + ": no line of text to read\n");
    r = run_interp("evidence " + quote(f.model.string()) + " --candidates " + quote(cand) + " --out " + quote(out));
    CHECK(r.status == 2);
}
