// interp sim: run the MuJoCo task suites (src/sim) with the scripted expert or a random policy;
// print per-task success, write camera frames, or record demonstrations for training.
#include <cstdio>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/table.h"
#include "core/atomic-file.h"
#include "core/error.h"
#include "core/progress.h"
#include "sim/expert.h"
#include "sim/frames.h"
#include "sim/rollout.h"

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

void print_tasks(const sim::Suite& suite) {
    std::printf("suite %s (%s): %zu tasks, %d steps, %d evaluation seeds\n", suite.name.c_str(), suite.path.c_str(),
                suite.tasks.size(), suite.max_steps, suite.eval_seeds);
    for (size_t i = 0; i < suite.tasks.size(); ++i)
        std::printf("  %2zu  %s  %s\n", i, pad(suite.tasks[i].name, 32).c_str(), suite.tasks[i].instruction.c_str());
}

void run(const Options& o) {
    if (o.policy != "expert" && o.policy != "random") usage_fail("--policy", "'", o.policy, "': expected expert or random");
    if (o.expert && o.policy != "expert") usage_fail("--expert", "contradicts --policy ", o.policy);
    const Size size = parse_size("--size", o.size);
    sim::Suite suite = o.suite_file.empty() ? sim::Suite::named(o.suite) : sim::Suite::load(o.suite_file);
    if (o.list) return print_tasks(suite);
    std::vector<int> tasks;
    if (o.task.empty())
        for (size_t i = 0; i < suite.tasks.size(); ++i) tasks.push_back(static_cast<int>(i));
    else
        tasks.push_back(suite.task_index(o.task));
    std::vector<uint64_t> seeds;
    if (o.one_seed) seeds.push_back(static_cast<uint64_t>(o.seed));
    else
        for (int64_t s = 0; s < (o.episodes > 0 ? o.episodes : suite.eval_seeds); ++s) seeds.push_back(static_cast<uint64_t>(s));
    if (!o.frames.empty() && tasks.size() * seeds.size() != 1) usage_fail("--frames", "records one episode: give --task and --seed");

    sim::Env env(*suite.scene);
    std::unique_ptr<sim::Camera> camera;
    if (!o.frames.empty()) camera = std::make_unique<sim::Camera>(*suite.scene, size.width, size.height);
    std::vector<sim::Image> frames;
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
            auto policy = [&](const sim::Observation&) { return o.policy == "random" ? random.act() : expert.act(env); };
            auto on_step = [&](const sim::Observation& observation, const sim::Action& action) {
                if (camera && observation.step % o.frame_every == 0) frames.push_back(camera->render(env, o.view));
                if (!o.record.empty()) demos += sim::demonstration_line(suite, task, seed, observation, action);
            };
            const sim::EpisodeResult r = sim::run_episode(suite, task, env, seed, policy, on_step);
            if (camera) frames.push_back(camera->render(env, o.view));
            stats[t].episodes += 1;
            stats[t].successes += r.success;
            stats[t].steps += r.steps();
            progress.advance();
        }
    }
    progress.finish();
    if (camera) sim::frames_write(o.frames, frames);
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
