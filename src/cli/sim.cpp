// interp sim: run the MuJoCo task suites (src/sim) with the scripted expert or a random policy;
// print per-task success, episode length and tool height and speed (sim/rollout.h evaluates),
// write camera frames, or record demonstrations for training. Parsing and printing only.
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

void print_tasks(const sim::Suite& suite) {
    std::printf("suite %s (%s): %zu tasks, %d steps, %d evaluation seeds\n", suite.name.c_str(), suite.path.c_str(),
                suite.tasks.size(), suite.max_steps, suite.eval_seeds);
    for (size_t i = 0; i < suite.tasks.size(); ++i)
        std::printf("  %2zu  %s  %s\n", i, pad(suite.tasks[i].name, 32).c_str(), suite.tasks[i].instruction.c_str());
}

std::vector<int> selected_tasks(const Options& o, const sim::Suite& suite) {
    if (!o.task.empty()) return {suite.task_index(o.task)};
    std::vector<int> tasks;
    for (size_t i = 0; i < suite.tasks.size(); ++i) tasks.push_back(static_cast<int>(i));
    return tasks;
}

std::vector<uint64_t> selected_seeds(const Options& o, const sim::Suite& suite) {
    if (o.one_seed) return {static_cast<uint64_t>(o.seed)};
    std::vector<uint64_t> seeds;
    for (int64_t s = 0; s < (o.episodes > 0 ? o.episodes : suite.eval_seeds); ++s) seeds.push_back(static_cast<uint64_t>(s));
    return seeds;
}

// A fresh expert or random policy per episode; the expert plans from the env's privileged state.
sim::PolicyMaker policy_maker(const Options& o, sim::Env& env) {
    if (o.policy == "random")
        return [](const sim::Task&, uint64_t seed) -> sim::Policy {
            return [random = sim::RandomPolicy(seed)](const sim::Observation&) mutable { return random.act(); };
        };
    return [&o, &env](const sim::Task& task, uint64_t seed) -> sim::Policy {
        sim::ExpertParams params;
        params.noise = o.noise;
        params.height_offset = o.height_offset;
        params.seed = seed;
        return [expert = sim::Expert(task, params), &env](const sim::Observation&) mutable { return expert.act(env); };
    };
}

// The figures `--json` prints for a task and for the suite, beside their names.
void add_stats(nlohmann::ordered_json& out, const sim::RolloutStats& s) {
    out["success_rate"] = s.success_rate;
    out["episodes"] = s.episodes;
    out["mean_steps"] = s.mean_steps;
    out["height_mean"] = s.height_mean;
    out["height_p95"] = s.height_p95;
    out["height_max"] = s.height_max;
    out["speed_mean"] = s.speed_mean;
}

void print_json(const Options& o, const sim::Suite& suite, const sim::SuiteEvaluation& e) {
    nlohmann::ordered_json out = {{"suite", suite.name}, {"policy", o.policy}};
    add_stats(out, e.stats);
    out["tasks"] = nlohmann::ordered_json::array();
    for (const sim::TaskEvaluation& t : e.tasks) {
        nlohmann::ordered_json task = {{"name", suite.tasks[t.task].name}, {"instruction", suite.tasks[t.task].instruction}};
        add_stats(task, t.stats);
        out["tasks"].push_back(task);
    }
    std::printf("%s\n", out.dump(2).c_str());
}

void print_table(const Options& o, const sim::Suite& suite, const sim::SuiteEvaluation& e) {
    std::printf("%s  %s  %s  %s  %s\n", pad("task", 32).c_str(), pad("success", 13).c_str(), pad("mean steps", 10).c_str(),
                pad("height mean/max", 15).c_str(), "instruction");
    for (const sim::TaskEvaluation& t : e.tasks) {
        const sim::RolloutStats& s = t.stats;
        char success[32], steps[16], height[32];
        std::snprintf(success, sizeof success, "%3d/%-3d %4.0f%%", s.successes, s.episodes, 100.0 * s.success_rate);
        std::snprintf(steps, sizeof steps, "%10.1f", s.mean_steps);
        std::snprintf(height, sizeof height, "%.3f/%.3f m", s.height_mean, s.height_max);
        std::printf("%s  %s  %s  %s  %s\n", pad(suite.tasks[t.task].name, 32).c_str(), pad(success, 13).c_str(), steps,
                    pad(height, 15).c_str(), suite.tasks[t.task].instruction.c_str());
    }
    const sim::RolloutStats& s = e.stats;
    std::printf("%s  %d/%d = %.1f%% (%s policy, at most %d steps of 50 ms); tool height mean %.3f m, max %.3f m\n",
                pad(cat("suite ", suite.name), 32).c_str(), s.successes, s.episodes, 100.0 * s.success_rate, o.policy.c_str(),
                suite.max_steps, s.height_mean, s.height_max);
}

void run(const Options& o) {
    if (o.policy != "expert" && o.policy != "random") usage_fail("--policy", "'", o.policy, "': expected expert or random");
    if (o.expert && o.policy != "expert") usage_fail("--expert", "contradicts --policy ", o.policy);
    const Size size = parse_size("--size", o.size);
    sim::Suite suite = o.suite_file.empty() ? sim::Suite::named(o.suite) : sim::Suite::load(o.suite_file);
    if (o.list) return print_tasks(suite);
    const std::vector<int> tasks = selected_tasks(o, suite);
    const std::vector<uint64_t> seeds = selected_seeds(o, suite);
    if (!o.frames.empty() && tasks.size() * seeds.size() != 1) usage_fail("--frames", "records one episode: give --task and --seed");

    sim::Env env(*suite.scene);
    std::unique_ptr<sim::Camera> camera;
    if (!o.frames.empty()) camera = std::make_unique<sim::Camera>(*suite.scene, size.width, size.height);
    std::vector<sim::Image> frames;
    std::string demos;
    Progress progress(cat("sim ", suite.name), tasks.size() * seeds.size(), "episodes", 1.0, !o.frames.empty());
    auto on_step = [&](const sim::Task& task, uint64_t seed, const sim::Observation& observation, const sim::Action& action) {
        if (camera && observation.step % o.frame_every == 0) frames.push_back(camera->render(env, o.view));
        if (!o.record.empty()) demos += sim::demonstration_line(suite, task, seed, observation, action);
    };
    auto on_end = [&](const sim::Task&, uint64_t, const sim::EpisodeResult&) {
        if (camera) frames.push_back(camera->render(env, o.view));
        progress.advance();
    };
    const sim::SuiteEvaluation evaluation = sim::evaluate_suite(suite, env, tasks, seeds, policy_maker(o, env), on_step, on_end);
    progress.finish();
    if (camera) sim::frames_write(o.frames, frames);
    if (!o.record.empty()) write_file_atomic(o.record, demos);

    if (o.json) return print_json(o, suite, evaluation);
    print_table(o, suite, evaluation);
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
