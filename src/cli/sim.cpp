// interp sim: run the MuJoCo task suites (src/sim) with the scripted expert or a random policy;
// print per-task success, write camera frames, or record demonstrations for training.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/table.h"
#include "core/atomic-file.h"
#include "core/error.h"
#include "core/png.h"
#include "core/progress.h"
#include "sim/camera.h"
#include "sim/expert.h"

namespace interp::cli {

namespace {

struct Options {
    std::string suite = "goal", suite_file, task, policy = "expert", frames, record, size = "320x240", view = "front";
    int64_t seed = 0, episodes = 0, frame_every = 5;
    bool one_seed = false;  // --seed given
    bool expert = false, json = false, list = false;
    double noise = 0, height_offset = 0;
};

struct TaskStats {
    int episodes = 0, successes = 0;
    double steps = 0;
};

std::pair<int, int> parse_size(const std::string& s) {
    int w = 0, h = 0;
    char x = 0;
    if (std::sscanf(s.c_str(), "%d%c%d", &w, &x, &h) != 3 || x != 'x' || w <= 0 || h <= 0)
        fail("--size '", s, "': expected WIDTHxHEIGHT, e.g. 320x240");
    return {w, h};
}

nlohmann::ordered_json observation_json(const sim::Observation& o) {
    nlohmann::ordered_json objects = nlohmann::ordered_json::object();
    for (const auto& p : o.objects) objects[p.name] = {{"pos", p.pos}, {"quat", p.quat}};
    return {{"ee_pos", o.ee_pos}, {"ee_vel", o.ee_vel}, {"gripper_opening", o.gripper_opening},
            {"ee_height", o.ee_height}, {"speed_cm_s", o.speed_cm_s}, {"objects", objects}};
}

void run(const Options& o) {
    sim::Suite suite = o.suite_file.empty() ? sim::Suite::named(o.suite) : sim::Suite::load(o.suite_file);
    if (o.list) {
        std::printf("suite %s (%s): %zu tasks, %d steps, %d evaluation seeds\n", suite.name.c_str(), suite.path.c_str(),
                    suite.tasks.size(), suite.max_steps, suite.eval_seeds);
        for (size_t i = 0; i < suite.tasks.size(); ++i)
            std::printf("  %2zu  %s  %s\n", i, pad(suite.tasks[i].name, 32).c_str(), suite.tasks[i].instruction.c_str());
        return;
    }
    if (o.policy != "expert" && o.policy != "random") fail("--policy '", o.policy, "': expected expert or random");
    if (o.expert && o.policy != "expert") fail("--expert and --policy ", o.policy, " contradict each other");
    std::vector<int> tasks;
    if (o.task.empty())
        for (size_t i = 0; i < suite.tasks.size(); ++i) tasks.push_back(static_cast<int>(i));
    else
        tasks.push_back(suite.task_index(o.task));
    std::vector<uint64_t> seeds;
    if (o.one_seed) seeds.push_back(static_cast<uint64_t>(o.seed));
    else
        for (int64_t s = 0; s < (o.episodes > 0 ? o.episodes : suite.eval_seeds); ++s) seeds.push_back(static_cast<uint64_t>(s));
    if (!o.frames.empty() && tasks.size() * seeds.size() != 1) fail("--frames records one episode: give --task and --seed");

    sim::Env env(*suite.scene);
    std::unique_ptr<sim::Camera> camera;
    std::unique_ptr<AtomicFolder> frames_dir;
    std::vector<sim::Image> frames;
    if (!o.frames.empty()) {
        auto [w, h] = parse_size(o.size);
        camera = std::make_unique<sim::Camera>(*suite.scene, w, h);
        frames_dir = std::make_unique<AtomicFolder>(o.frames);
    }
    std::string demos;
    std::vector<TaskStats> stats(suite.tasks.size());
    Progress progress(cat("sim ", suite.name), tasks.size() * seeds.size(), "episodes", 1.0, !o.frames.empty());
    for (int t : tasks) {
        const sim::Task& task = suite.tasks[t];
        for (uint64_t seed : seeds) {
            sim::ExpertParams params;
            params.noise = o.noise;
            params.height_offset = o.height_offset;
            params.seed = seed;
            sim::Expert expert(task, params);
            sim::RandomPolicy random(seed);
            auto policy = [&](const sim::Env& e) { return o.policy == "random" ? random.act() : expert.act(e); };
            auto on_step = [&](const sim::Env& e, const sim::Action& a) {
                if (camera && e.steps() % o.frame_every == 0) frames.push_back(camera->render(env, o.view));
                if (!o.record.empty()) {
                    nlohmann::ordered_json line = {{"suite", suite.name}, {"task", task.name}, {"seed", seed},
                                                   {"step", e.steps()}, {"instruction", task.instruction},
                                                   {"observation", observation_json(e.observe())},
                                                   {"action", {a.dx, a.dy, a.dz, a.gripper}}};
                    demos += line.dump() + "\n";
                }
            };
            sim::EpisodeResult r = sim::run_episode(suite, task, env, seed, policy, on_step);
            if (camera) frames.push_back(camera->render(env, o.view));
            stats[t].episodes += 1;
            stats[t].successes += r.success;
            stats[t].steps += r.steps;
            progress.advance();
        }
    }
    progress.finish();

    if (frames_dir) {
        for (size_t i = 0; i < frames.size(); ++i) {
            char name[32];
            std::snprintf(name, sizeof name, "/frame_%04zu.png", i);
            png_write(frames_dir->path() + name, frames[i].width, frames[i].height, frames[i].rgb);
        }
        // At most 24 tiles: every k-th frame and the last one.
        std::vector<sim::Image> tiles;
        size_t stride = (frames.size() + 23) / 24;
        for (size_t i = 0; i < frames.size(); i += stride) tiles.push_back(frames[i]);
        if ((frames.size() - 1) % stride) tiles.push_back(frames.back());
        sim::Image sheet = sim::contact_sheet(tiles, 6);
        png_write(frames_dir->path() + "/contact_sheet.png", sheet.width, sheet.height, sheet.rgb);
        frames_dir->commit();
    }
    if (!o.record.empty()) write_file_atomic(o.record, demos);

    int total = 0, successes = 0;
    for (int t : tasks) total += stats[t].episodes, successes += stats[t].successes;
    double rate = total ? static_cast<double>(successes) / total : 0.0;
    if (o.json) {
        nlohmann::ordered_json out = {{"suite", suite.name}, {"policy", o.policy}, {"success_rate", rate}, {"tasks", nlohmann::ordered_json::array()}};
        for (int t : tasks)
            out["tasks"].push_back({{"name", suite.tasks[t].name},
                                    {"instruction", suite.tasks[t].instruction},
                                    {"success_rate", static_cast<double>(stats[t].successes) / stats[t].episodes},
                                    {"episodes", stats[t].episodes},
                                    {"mean_steps", stats[t].steps / stats[t].episodes}});
        std::printf("%s\n", out.dump(2).c_str());
        return;
    }
    std::printf("%s  %s  %s  %s\n", pad("task", 32).c_str(), pad("success", 13).c_str(), pad("mean steps", 10).c_str(), "instruction");
    for (int t : tasks) {
        const TaskStats& s = stats[t];
        char success[32], steps[16];
        std::snprintf(success, sizeof success, "%3d/%-3d %4.0f%%", s.successes, s.episodes, 100.0 * s.successes / s.episodes);
        std::snprintf(steps, sizeof steps, "%10.1f", s.steps / s.episodes);
        std::printf("%s  %s  %s  %s\n", pad(suite.tasks[t].name, 32).c_str(), pad(success, 13).c_str(), steps,
                    suite.tasks[t].instruction.c_str());
    }
    std::printf("%s  %d/%d = %.1f%% (%s policy, at most %d steps of 50 ms)\n", pad(cat("suite ", suite.name), 32).c_str(),
                successes, total, 100.0 * rate, o.policy.c_str(), suite.max_steps);
    if (!o.frames.empty()) std::printf("wrote %zu frames and contact_sheet.png to %s\n", frames.size(), o.frames.c_str());
    if (!o.record.empty()) std::printf("wrote demonstrations to %s\n", o.record.c_str());
}

}  // namespace

void add_sim_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("sim", "Run the MuJoCo task suites (spatial, object, goal, long) with the scripted expert or a random policy");
    static Options o;
    cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal or long")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)");
    cmd->add_option("--task", o.task, "One task, by name or 0-based index (default: every task)");
    auto* seed = cmd->add_option("--seed", o.seed, "One episode from this seed (default: the suite's evaluation seeds)")
                     ->check(CLI::NonNegativeNumber)
                     ->each([](const std::string&) { o.one_seed = true; });
    cmd->add_option("--episodes", o.episodes, "Episodes per task: seeds 0..N-1 (default: the suite's eval_seeds, 50)")
        ->check(CLI::PositiveNumber)
        ->excludes(seed);
    cmd->add_flag("--expert", o.expert, "Act with the scripted expert (the default policy)");
    cmd->add_option("--policy", o.policy, "expert or random")->capture_default_str();
    cmd->add_option("--noise", o.noise, "Std of Gaussian noise on the expert's moves (m per step)");
    cmd->add_option("--height-offset", o.height_offset, "Carry objects this much higher than the expert would (m)");
    cmd->add_flag("--json", o.json, "Print the results as JSON");
    cmd->add_flag("--list", o.list, "List the suite's tasks and exit");
    cmd->add_option("--frames", o.frames, "Write camera frames and contact_sheet.png of the episode to this folder");
    cmd->add_option("--frame-every", o.frame_every, "Steps between frames")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--size", o.size, "Frame size WIDTHxHEIGHT")->capture_default_str();
    cmd->add_option("--camera", o.view, "Camera: front, side or top")->capture_default_str();
    cmd->add_option("--record", o.record, "Write (observation, instruction, action) demonstrations as JSON lines to this file");
    cmd->footer(
        "\nExamples:\n"
        "  interp sim --suite goal --list\n"
        "  interp sim --suite long --expert --json                     # every task, the 50 evaluation seeds\n"
        "  interp sim --suite goal --task 3 --seed 7 --frames frames/  # PNG frames and contact_sheet.png\n"
        "  interp sim --suite spatial --height-offset 0.15            # the expert flying 15 cm too high\n"
        "  interp sim --suite object --episodes 20 --noise 0.002 --record demos.jsonl\n");
    cmd->callback([] { run(o); });
}

}  // namespace interp::cli
