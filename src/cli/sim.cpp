// interp sim: run the MuJoCo task suites (src/sim) with the scripted expert, a random policy or a
// learned policy folder (src/vla/policy.h, optionally steered by a neuron set's FFN hook); print
// per-task success, episode length and tool height and speed (sim/rollout.h evaluates), write
// camera frames, or record demonstrations for training. Episodes run side by side over
// --threads, each in an Env of its own, gathered in the order of the tasks and seeds, so the
// results do not depend on the thread count. Parsing and printing only.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/openvla-options.h"
#include "src/cli/table.h"
#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"
#include "src/dist/wire.h"
#include "src/model/ffn-hook.h"
#include "src/sim/expert.h"
#include "src/sim/frames.h"
#include "src/sim/rollout.h"
#include "src/steer/selection.h"
#include "src/vla/policy-model.h"

namespace interp::cli {

namespace {

struct Options {
    std::string suite = "goal", suite_file, task, policy = "expert", frames, record, size = "320x240", view = "front";
    std::string seeds, set, mode = "replace";
    vla::OpenVlaOptions openvla;
    int64_t seed = 0, episodes = 0, frame_every = 5;
    int threads = 0;  // 0: every core
    bool one_seed = false;  // --seed given
    bool hook_options = false;  // --mode or --alpha given
    bool expert = false, json = false, list = false;
    double noise = 0, height_offset = 0;
    float alpha = 0;

    bool learned() const { return policy != "expert" && policy != "random"; }
};

// A learned policy and the hook its episodes run with (mode none without --set).
struct Learned {
    std::unique_ptr<vla::PolicyModel> model;
    model::FfnHook hook;
};

void print_tasks(const sim::Suite& suite) {
    std::printf("suite %s (%s): %zu tasks, %d steps, %d evaluation seeds\n", suite.name.c_str(), suite.path.c_str(),
                suite.tasks.size(), suite.max_steps, suite.eval_seeds);
    for (size_t i = 0; i < suite.tasks.size(); ++i)
        std::printf("  %2zu  %s  %s\n", i, pad(suite.tasks[i].name, 32).c_str(), suite.tasks[i].instruction.c_str());
}

std::vector<uint64_t> selected_seeds(const Options& o, const sim::Suite& suite) {
    if (o.one_seed) return {static_cast<uint64_t>(o.seed)};
    IndexRange range{0, o.episodes > 0 ? o.episodes : suite.eval_seeds};
    if (!o.seeds.empty()) range = parse_range("--seeds", o.seeds);
    std::vector<uint64_t> seeds;
    for (int64_t s = range.begin; s < range.end; ++s) seeds.push_back(static_cast<uint64_t>(s));
    return seeds;
}

// A fresh policy per episode: the learned one with its own KV cache and the hook, the random one
// from the seed, the expert planning from the env's privileged state.
sim::PolicyMaker policy_maker(const Options& o, const Learned& learned, sim::Env& env) {
    if (learned.model)
        return [&learned, &env](const sim::Task& task, uint64_t) -> sim::Policy {
            std::shared_ptr<vla::PolicyRun> run = learned.model->start(task.instruction);
            run->hook() = learned.hook;
            return [run, &env](const sim::Observation& observation) { return run->act(observation, env); };
        };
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

void print_json(const Options& o, const Learned& learned, const sim::Suite& suite, const std::vector<uint64_t>& seeds,
                const sim::SuiteEvaluation& e) {
    nlohmann::ordered_json out = {{"suite", suite.name}, {"policy", o.learned() ? "learned" : o.policy}};
    if (learned.model) {
        out["policy_folder"] = std::filesystem::absolute(learned.model->dir()).lexically_normal().string();
        out["fingerprint"] = learned.model->checkpoint().fingerprint();
        out["hook"] = nullptr;
        if (!o.set.empty())
            out["hook"] = {{"set", o.set}, {"mode", o.mode}, {"alpha", o.alpha}, {"neurons", learned.hook.neurons.size()}};
    }
    out["seeds"] = {{"first", seeds.front()}, {"last", seeds.back()}, {"count", seeds.size()}};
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
    // How the policy ran: steered by a set (its hook) or not, and an OpenVLA checkpoint's key.
    const std::string how = cat(o.set.empty() ? "" : cat(", steered by ", o.set, " (", o.mode, " ", o.alpha, ")"),
                                o.openvla.unnorm_key.empty() ? "" : cat(", unnorm key ", o.openvla.unnorm_key));
    std::printf("%s  %d/%d = %.1f%% (%s policy%s, at most %d steps of 50 ms); tool height mean %.3f m, max %.3f m\n",
                pad(cat("suite ", suite.name), 32).c_str(), s.successes, s.episodes, 100.0 * s.success_rate, o.policy.c_str(),
                how.c_str(), suite.max_steps, s.height_mean, s.height_max);
}

// Bad usage, found before anything loads.
void check_usage(const Options& o) {
    if (o.learned() && !std::filesystem::is_directory(o.policy))
        usage_fail("--policy", "'", o.policy, "' is no folder: give expert, random, a policy folder (models/minivla) or an OpenVLA checkpoint");
    if (o.expert && o.policy != "expert") usage_fail("--expert", "contradicts --policy ", o.policy);
    if (!o.set.empty() && !o.learned()) usage_fail("--set", "steers a learned policy: give --policy DIR");
    if (o.hook_options && o.set.empty()) usage_fail("--alpha", "--mode and --alpha set the hook of a neuron set: give --set S.json");
}

// The policy folder, checked against the suite, and the neuron set's hook; an OpenVLA policy's
// forward passes get the cores the `episodes` leave (one episode with --frames: all of them).
Learned learned_policy(const Options& o, const sim::Suite& suite, int64_t episodes) {
    Learned learned;
    if (!o.learned() && openvla_options_given(o.openvla))
        usage_fail("--unnorm-key", "--unnorm-key, --center-crop and --activations run an OpenVLA --policy: give --policy DIR");
    if (!o.learned()) return learned;
    learned.model = vla::policy_open(o.policy, o.openvla, dist::cores_per_unit(episodes, o.frames.empty() ? o.threads : 1));
    learned.model->check_suite(suite);
    if (!o.set.empty())
        learned.hook = model::ffn_hook_make(steer::steer_set_read(o.set, *learned.model).neurons, *model::hook_mode_from_name(o.mode), o.alpha);
    return learned;
}

// What the episodes leave beside their results: camera frames (one episode) and demonstrations.
struct EpisodeOutputs {
    std::vector<sim::Image> frames;
    std::string demos;
};

// An episode and the demonstration lines it recorded, on their way to rank 0.
std::string pack(const sim::EpisodeResult& episode, const std::string& demos) {
    dist::Packer out;
    out.put(episode.success).put(episode.trace).put(demos);
    return out.take();
}

// Every (task, seed) episode through the episode farm (dist::gather_units: over the ranks, and
// within a rank over --threads), each in an Env of its own; rank 0 gathers the episodes and their
// demonstrations in the order of the tasks, then the seeds (other ranks return an empty evaluation).
sim::SuiteEvaluation run_episodes(const Options& o, const Learned& learned, const sim::Suite& suite, const std::vector<int>& tasks,
                                  const std::vector<uint64_t>& seeds, sim::Camera* camera, EpisodeOutputs& outputs) {
    const int64_t n_seeds = static_cast<int64_t>(seeds.size()), n = static_cast<int64_t>(tasks.size()) * n_seeds;
    std::vector<sim::EpisodeResult> episodes(n);
    std::vector<std::string> demos(n);
    UnitProgress progress(cat("sim ", suite.name), n, static_cast<uint64_t>(suite.max_steps), "episodes", camera != nullptr || !dist::is_root());
    dist::gather_units(
        n, camera ? 1 : o.threads,  // frames are one episode's, in order
        [&](int64_t j) {
            sim::Env env(*suite.scene);
            std::string recorded;
            auto on_step = [&](const sim::Task& task, uint64_t seed, const sim::Observation& observation, const sim::Action& action) {
                if (camera && observation.step % o.frame_every == 0) outputs.frames.push_back(camera->render(env, o.view));
                if (!o.record.empty()) recorded += sim::demonstration_line(suite, task, seed, observation, action);
                progress.step(static_cast<uint64_t>(j));
            };
            auto on_end = [&](const sim::Task&, uint64_t, const sim::EpisodeResult&) {
                if (camera) outputs.frames.push_back(camera->render(env, o.view));
            };
            sim::SuiteEvaluation one = sim::evaluate_suite(suite, env, {tasks[j / n_seeds]}, {seeds[j % n_seeds]},
                                                           policy_maker(o, learned, env), on_step, on_end);
            return pack(one.tasks.front().episodes.front(), recorded);
        },
        [&](int64_t j, std::string&& bytes) {
            dist::Unpacker in(bytes);
            in.get(episodes[j].success), in.get(episodes[j].trace), in.get(demos[j]);
            progress.done(static_cast<uint64_t>(j));
        });
    progress.finish();
    if (!dist::is_root()) return {};
    for (std::string& d : demos) outputs.demos += d;

    std::vector<sim::TaskEvaluation> evaluated;
    for (size_t t = 0; t < tasks.size(); ++t) {
        sim::TaskEvaluation& te = evaluated.emplace_back();
        te.task = tasks[t];
        te.episodes.assign(std::make_move_iterator(episodes.begin() + t * n_seeds),
                           std::make_move_iterator(episodes.begin() + (t + 1) * n_seeds));
    }
    return sim::suite_evaluation(std::move(evaluated));
}

void run(const Options& o) {
    check_usage(o);
    const Size size = parse_size("--size", o.size);
    if (!o.frames.empty() && dist::ranks() > 1) usage_fail("--frames", "records one episode: run it without mpirun");
    // Every rank reads the suite, the policy and the set at the same paths; a failure on any is said once.
    sim::Suite suite;
    std::vector<int> tasks;
    std::vector<uint64_t> seeds;
    Learned learned;
    dist::collective([&] {
        suite = sim::Suite::chosen(o.suite, o.suite_file);
        if (o.list) return;
        tasks = steer::selected_tasks(o.task, suite);
        seeds = selected_seeds(o, suite);
        if (!o.frames.empty() && tasks.size() * seeds.size() != 1) usage_fail("--frames", "records one episode: give --task and --seed");
        learned = learned_policy(o, suite, static_cast<int64_t>(tasks.size() * seeds.size()));
    });
    if (o.list) {
        if (dist::is_root()) print_tasks(suite);
        return;
    }

    std::unique_ptr<sim::Camera> camera;
    if (!o.frames.empty()) camera = std::make_unique<sim::Camera>(*suite.scene, size.width, size.height);
    EpisodeOutputs outputs;
    const sim::SuiteEvaluation evaluation = run_episodes(o, learned, suite, tasks, seeds, camera.get(), outputs);
    if (!dist::is_root()) return;
    if (camera) sim::frames_write(o.frames, outputs.frames);
    if (!o.record.empty()) write_file_atomic(o.record, outputs.demos);

    if (o.json) return print_json(o, learned, suite, seeds, evaluation);
    print_table(o, suite, evaluation);
    if (!o.frames.empty()) std::printf("wrote %zu frames and contact_sheet.png to %s\n", outputs.frames.size(), o.frames.c_str());
    if (!o.record.empty()) std::printf("wrote demonstrations to %s\n", o.record.c_str());
}

}  // namespace

void add_sim_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("sim", "Run the MuJoCo task suites (spatial, object, goal, long) with the scripted expert, a random "
                                          "policy or a learned policy folder");
    static Options o;
    cmd->add_option("--suite", o.suite, "Suite: spatial, object, goal or long")->capture_default_str();
    cmd->add_option("--suite-file", o.suite_file, "A suite file of your own (interp.suite/1, see src/sim/suite.h)");
    cmd->add_option("--task", o.task, "One task, by name or 0-based index (default: every task)");
    auto* seed = cmd->add_option("--seed", o.seed, "One episode from this seed (default: the suite's evaluation seeds)")
                     ->check(non_negative())
                     ->each([](const std::string&) { o.one_seed = true; });
    auto* episodes = cmd->add_option("--episodes", o.episodes, "Episodes per task: seeds 0..N-1 (default: the suite's eval_seeds, 50)")
                         ->check(positive())
                         ->excludes(seed);
    cmd->add_option("--seeds", o.seeds, "Episodes from the seeds A-B (inclusive) or one seed A")->excludes(seed)->excludes(episodes);
    cmd->add_flag("--expert", o.expert, "Act with the scripted expert (the default policy)");
    cmd->add_option("--policy", o.policy, "expert, random, a policy folder (interp train-policy writes one) or an OpenVLA checkpoint")->capture_default_str();
    add_openvla_options(cmd, o.openvla, "With an OpenVLA --policy");
    cmd->add_option("--set", o.set, "Neuron set (interp.neuron_set/1) whose FFN hook steers the learned policy");
    cmd->add_option("--mode", o.mode, "What the hook does to each neuron's activation m: replace (m = alpha), add, scale")
        ->check(CLI::IsMember({"replace", "add", "scale"}))
        ->capture_default_str()
        ->each([](const std::string&) { o.hook_options = true; });
    cmd->add_option("--alpha", o.alpha, "The hook's coefficient, the same for every neuron of the set")
        ->capture_default_str()
        ->each([](const std::string&) { o.hook_options = true; });
    add_threads_option(cmd, o.threads, "Episodes run side by side");
    cmd->add_option("--noise", o.noise, "Std of Gaussian noise on the expert's moves (m per step)");
    cmd->add_option("--height-offset", o.height_offset, "Carry objects this much higher than the expert would (m)");
    cmd->add_flag("--json", o.json, "Print the results as JSON");
    cmd->add_flag("--list", o.list, "List the suite's tasks and exit");
    cmd->add_option("--frames", o.frames, "Write camera frames and contact_sheet.png of the episode to this folder")
        ->check(output_path(Output::folder));
    cmd->add_option("--frame-every", o.frame_every, "Steps between frames")->capture_default_str()->check(positive());
    cmd->add_option("--size", o.size, "Frame size WIDTHxHEIGHT")->capture_default_str();
    cmd->add_option("--camera", o.view, "Camera: front, side or top")->capture_default_str();
    cmd->add_option("--record", o.record, "Write (observation, instruction, action) demonstrations as JSON lines to this file")
        ->check(output_path(Output::file));
    cmd->footer(
        "\nExamples:\n"
        "  interp sim --suite goal --list\n"
        "  interp sim --suite long --expert --json                     # every task, the 50 evaluation seeds\n"
        "  interp sim --suite goal --task 3 --seed 7 --frames frames/  # PNG frames and contact_sheet.png\n"
        "  interp sim --suite spatial --height-offset 0.15            # the expert flying 15 cm too high\n"
        "  interp sim --suite object --episodes 20 --noise 0.002 --record demos.jsonl\n"
        "  interp sim --suite goal --policy models/minivla --seeds 0-49 --threads 2 --json\n"
        "  interp sim --suite goal --policy models/minivla --set up.json --mode replace --alpha 10\n"
        "  mpirun -n 4 interp sim --suite long --policy models/minivla --seeds 0-49 --json   # episodes shared over ranks\n");
    cmd->callback([] {
        o.threads = thread_count(o.threads);
        run(o);
    });
}

}  // namespace interp::cli
