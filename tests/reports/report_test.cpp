#include "reports/report.h"

#include <cmath>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"
#include "reports/figures.h"
#include "src/core/error.h"

using namespace interp;
using namespace interp::reports;
using nlohmann::json;

namespace {

// An eval document read as `interp report --eval` reads a file.
steer::EvalFile eval_of(const json& j, const std::string& path) {
    return steer::eval_from_json(nlohmann::ordered_json::parse(j.dump()), path);
}

}  // namespace

namespace {

// A candidates file written by hand, with token pieces that need escaping.
nlohmann::ordered_json fixture_json() {
    using json = nlohmann::ordered_json;
    json neurons = json::array();
    const char* pieces[] = {"<b>bold</b>", "&amp;", "\"quoted\"", "it's", "\xc3\xa9t\xc3\xa9\xe2\x96\x81"};
    for (int i = 0; i < 12; ++i) {
        json top = json::array();
        for (int t = 0; t < 5; ++t)
            top.push_back({{"id", t}, {"piece", pieces[(i + t) % 5]}, {"p", 0.5 / (t + 1)}, {"on_concept", t == 0}});
        neurons.push_back({{"rank", i + 1}, {"layer", 2 + i % 6}, {"index", 10 * i}, {"flat", (2 + i % 6) * 128 + 10 * i},
                           {"matched_token", i % 2 ? "up" : "down"}, {"cosine", 1.0 - 0.05 * i},
                           {"cosines", {{"\xe2\x96\x81up", 0.9 - 0.05 * i}, {"\xe2\x96\x81" "down", 0.1 + 0.05 * i}}},
                           {"purity", 0.9}, {"suggested", i < 4 ? "keep" : "reject"}, {"top_tokens", top}});
    }
    return {{"schema", "interp.candidates/1"},
            {"model", {{"fingerprint", "xxh3:0123"}, {"dir", "/models/m"}, {"layers", 8}, {"d_model", 32}, {"d_ff", 128}}},
            {"concept", {{"name", "motion"}, {"words", {"up", "down"}}}},
            {"neurons", neurons}};
}

Candidates fixture() { return candidates_from_json(fixture_json(), "c.json"); }

// Evaluation results written by hand in the interp.eval/1 schema: height steering, two suites, four
// methods, three episodes each, 80 control steps of 0.05 s.
json eval_fixture() {
    json episodes = json::array();
    const std::vector<std::pair<std::string, double>> methods = {{"none", 0.12}, {"static C=10", 0.30}, {"PID", 0.24}, {"PPO λ=200", 0.26}};
    for (const char* suite : {"spatial", "goal"})
        for (const auto& [method, level] : methods)
            for (int seed = 0; seed < 3; ++seed) {
                std::vector<double> h, a;
                for (int t = 0; t < 80; ++t) {
                    h.push_back(0.12 + (level - 0.12) * (1 - std::exp(-t / 15.0)) + 0.01 * std::sin(t + seed));
                    a.push_back(method == "none" ? 0.0 : method == "static C=10" ? 10.0 : 20.0 * std::exp(-t / 30.0) + 2 * seed);
                }
                json trace = {{"height_m", h}};
                if (method != "none") trace["alpha"] = a;
                episodes.push_back({{"suite", suite}, {"task", seed}, {"seed", seed}, {"method", method},
                                    {"success", method == "none" || seed != 0}, {"trace", trace}});
            }
    return {{"schema", "interp.eval/1"}, {"concept", "height"}, {"dt_s", 0.05}, {"height_threshold_m", 0.2}, {"episodes", episodes}};
}

json check_html(const test::fs::path& page) {
    auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/reports/check_html.py") + " " +
                       test::quote(page.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return json::parse(r.out);
}

}  // namespace

TEST_CASE("report: well-formed HTML, every figure present at its stated size and not blank, tokens escaped") {
    test::TempDir dir;
    const auto out = dir / "report";
    report_write(out.string(), fixture(), "candidates.json", {eval_of(eval_fixture(), "eval.json")});
    const json page = check_html(out / "index.html");
    CHECK_MESSAGE(page["ok"] == true, page["errors"].dump());
    // histogram, heat map; per suite a figure per metric (height, p95, AAT, success), height and alpha over time
    REQUIRE(page["images"].size() == 2 + 2 * 6);
    for (const auto& img : page["images"]) {
        int w = 0, h = 0;
        const double variance = test::png_pixel_variance((out / img["src"].get<std::string>()).string(), w, h);
        CHECK(std::to_string(w) == img["width"].get<std::string>());
        CHECK(std::to_string(h) == img["height"].get<std::string>());
        CHECK(variance > 100.0);
    }
    const std::string html = test::read_file(out / "index.html");
    CHECK(html.find("&lt;b&gt;bold&lt;/b&gt;") != std::string::npos);
    CHECK(html.find("<b>bold") == std::string::npos);
    CHECK(html.find("&amp;amp;") != std::string::npos);
    CHECK(html.find("&quot;quoted&quot;") != std::string::npos);
    CHECK(html.find("it&apos;s") != std::string::npos);
    CHECK(html.find("\xc3\xa9t\xc3\xa9") != std::string::npos);  // UTF-8 kept as is (the page says utf-8)
    const std::string text = page["text"];
    CHECK(text.find("<b>bold</b>") != std::string::npos);  // and a browser shows the piece as written
    CHECK(text.find("layer 7 · neuron 50") != std::string::npos);
    // A steering section per suite, every method side by side with intervals.
    CHECK(text.find("height steering on spatial") != std::string::npos);
    CHECK(text.find("height steering on goal") != std::string::npos);
    CHECK(html.find("<th class=\"num\">AAT (m·s)</th>") != std::string::npos);
    CHECK(html.find("<td>PID</td>") != std::string::npos);
    CHECK(html.find("<td>static C=10</td>") != std::string::npos);
}

TEST_CASE("report: steering metrics follow CTRL-STEER's definitions") {
    // One episode: height 0.1 m for 10 steps then 0.3 m for 10 steps, dt 0.1 s, threshold 0.2 m.
    std::vector<double> h(10, 0.1);
    h.insert(h.end(), 10, 0.3);
    json eval = {{"schema", "interp.eval/1"}, {"concept", "height"}, {"dt_s", 0.1}, {"height_threshold_m", 0.2},
                 {"episodes", {{{"suite", "s"}, {"method", "PID"}, {"success", true}, {"trace", {{"height_m", h}, {"alpha", h}}}}}}};
    test::TempDir dir;
    report_write((dir / "r").string(), fixture(), "c.json", {eval_of(eval, "e.json")});
    const std::string html = test::read_file(dir / "r" / "index.html");
    CHECK(html.find("<td class=\"num\">0.200 [0.200, 0.200]</td>") != std::string::npos);  // mean height
    CHECK(html.find("<td class=\"num\">0.300 [0.300, 0.300]</td>") != std::string::npos);  // 95th percentile
    CHECK(html.find("<td class=\"num\">0.100 [0.100, 0.100]</td>") != std::string::npos);  // AAT: 10 steps x 0.1 m x 0.1 s
    CHECK(html.find("<td class=\"num\">100.0 [100.0, 100.0]</td>") != std::string::npos);  // success rate
    // Speed: SAT is the mean excess over 20 cm/s of the steps above it.
    json speed = {{"schema", "interp.eval/1"}, {"concept", "speed"}, {"dt_s", 0.05},
                  {"episodes", {{{"suite", "s"}, {"method", "static"}, {"success", false},
                                 {"trace", {{"speed_cm_s", {10.0, 25.0, 35.0, 15.0}}}}}}}};
    report_write((dir / "r2").string(), fixture(), "c.json", {eval_of(speed, "s.json")});
    const std::string html2 = test::read_file(dir / "r2" / "index.html");
    CHECK(html2.find("<td class=\"num\">21.2 [21.2, 21.2]</td>") != std::string::npos);  // mean speed (21.25 rounded)
    CHECK(html2.find("<td class=\"num\">10.0 [10.0, 10.0]</td>") != std::string::npos);  // SAT = mean(5, 15)
    json bad = eval;
    bad["episodes"][0].erase("trace");
    CHECK(test::error_of([&] { report_write((dir / "r3").string(), fixture(), "c.json", {eval_of(bad, "bad.json")}); }) ==
          "bad.json: episodes[0].trace: missing");
    CHECK_FALSE(test::fs::exists(dir / "r3"));
}

TEST_CASE("report: figures draw any series PLplot is given: huge, constant, non-finite and empty") {
    // A constant series at 9.2e18 once left PLplot on plwind(x, x): "Invalid window limits", and
    // no return. Every case here must come back with a PNG that is not blank.
    test::TempDir dir;
    const double huge = 9.2e18, inf = HUGE_VAL, nan = std::nan("");
    const std::vector<std::vector<Series>> cases = {
        {{"huge", {0, 1, 2}, {huge, huge, huge}}},
        {{"a", {huge}, {0.5}}, {"b", {huge}, {0.5}}},
        {{"mixed", {0, 1, 2, 3}, {0.1, inf, nan, -huge}}},
        {{"all bad", {nan, inf}, {nan, -inf}}},
        {{"empty", {}, {}}},
        {{"flat", {0, 1}, {0.25, 0.25}}, {"tiny", {0, 1}, {1e-300, 2e-300}}},
        {{"wide", {-1.7e308, 1.7e308}, {-1.7e308, 1.7e308}}},
    };
    for (size_t i = 0; i < cases.size(); ++i) {
        CAPTURE(i);
        for (const bool lines : {true, false}) {
            const std::string file = cat(lines ? "lines-" : "points-", i, ".png");
            const Figure f = lines ? figure_lines(dir.path().string(), file, cases[i], "x", "y", "t")
                                   : figure_points(dir.path().string(), file, cases[i], "x", "y", "t");
            int w = 0, h = 0;
            CHECK(test::png_pixel_variance((dir / file).string(), w, h) > 0);
            CHECK(w == f.width);
        }
    }
    const Figure heat = figure_heatmap(dir.path().string(), "heat.png", {{0.5, nan}, {inf, -1}}, {"r0", "r1"}, {"c0", "c1"}, "t", 0.3, 0.3);
    int w = 0, h = 0;
    CHECK(test::png_pixel_variance((dir / "heat.png").string(), w, h) > 0);
    CHECK(w == heat.width);
}

TEST_CASE("report: the folder appears whole, replaces an older report, and never overwrites other files") {
    test::TempDir dir;
    const auto out = dir / "report";
    report_write(out.string(), fixture(), "c.json");
    report_write(out.string(), fixture(), "c.json");  // replacing a report is fine
    CHECK(test::fs::exists(out / "index.html"));
    test::fs::create_directory(dir / "mine");
    test::write_file(dir / "mine" / "notes.txt", "keep me");
    CHECK(test::error_of([&] { report_write((dir / "mine").string(), fixture(), "c.json", {}); })
              .find("exists and holds something other than a report") != std::string::npos);
    CHECK(test::read_file(dir / "mine" / "notes.txt") == "keep me");
    nlohmann::ordered_json bad = fixture_json();
    bad["schema"] = "interp.something/1";
    CHECK(test::error_of([&] { report_write((dir / "x").string(), candidates_from_json(bad, "c.json"), "c.json"); })
              .find("c.json: schema 'interp.something/1', expected 'interp.candidates/1'") == 0);
    CHECK_FALSE(test::fs::exists(dir / "x"));
}

TEST_CASE("report: a headless Chromium screenshot of a report shows the page") {
    if (test::run("command -v chromium").status != 0) return test::skip("chromium is not installed (scripts/setup.sh installs it)");
    test::TempDir dir;
    report_write((dir / "report").string(), fixture(), "candidates.json", {eval_of(eval_fixture(), "eval.json")});
    const auto shot = dir / "shot.png";
    auto r = test::run(test::quote(INTERP_TESTS_DIR "/../scripts/screenshot.sh") + " " +
                       test::quote((dir / "report" / "index.html").string()) + " " + test::quote(shot.string()) + " 1200x1600");
    REQUIRE_MESSAGE(r.status == 0, r.err);
    int w = 0, h = 0;
    CHECK(test::png_pixel_variance(shot.string(), w, h) > 100.0);
    CHECK(w == 1200);
    CHECK(h == 1600);
}
