// The episode loop, the suite evaluation over it, and the demonstration records.
#include "src/sim/rollout.h"

#include <algorithm>
#include <cmath>

#include "src/core/stats.h"

namespace interp::sim {

namespace {

// The episode loop; with `last` >= 0 it stops once the policy has chosen step `last`'s action,
// before applying it. Returns whether it stopped there.
bool episode_loop(const Suite& suite, const Task& task, Env& env, uint64_t seed, const Policy& policy, const StepObserver& on_step,
                  int last, EpisodeResult& result) {
    task_reset(task, suite, env, seed);
    while (result.steps() < suite.max_steps) {
        const Observation observation = env.observe();
        const Action action = policy(observation);
        if (on_step) on_step(observation, action);
        result.trace.push_back({observation.ee_height, observation.speed_cm_s, action});
        if (observation.step == last) return true;
        env.step(action);
        if (task_success(task, env)) {
            result.success = true;
            break;
        }
    }
    return false;
}

}  // namespace

EpisodeResult run_episode(const Suite& suite, const Task& task, Env& env, uint64_t seed, const Policy& policy,
                          const StepObserver& on_step) {
    EpisodeResult result;
    episode_loop(suite, task, env, seed, policy, on_step, -1, result);
    return result;
}

bool run_episode_until(const Suite& suite, const Task& task, Env& env, uint64_t seed, const Policy& policy, int last,
                       EpisodeResult* result) {
    EpisodeResult own;
    return episode_loop(suite, task, env, seed, policy, {}, last, result ? *result : own);
}

RolloutStats rollout_stats(const std::vector<const EpisodeResult*>& episodes) {
    RolloutStats s;
    std::vector<double> heights;
    double speed_sum = 0;
    for (const EpisodeResult* e : episodes) {
        s.episodes += 1;
        s.successes += e->success;
        for (const StepRecord& step : e->trace) {
            heights.push_back(step.ee_height);
            speed_sum += step.speed_cm_s;
        }
    }
    if (s.episodes == 0) return s;
    const double steps = static_cast<double>(heights.size());
    s.success_rate = static_cast<double>(s.successes) / s.episodes;
    s.mean_steps = steps / s.episodes;
    if (heights.empty()) return s;
    double height_sum = 0;
    for (double h : heights) height_sum += h;
    s.height_mean = height_sum / steps;
    s.speed_mean = speed_sum / steps;
    s.height_max = *std::max_element(heights.begin(), heights.end());
    s.height_p95 = percentile_linear(std::move(heights), 95);
    return s;
}

SuiteEvaluation suite_evaluation(std::vector<TaskEvaluation> tasks) {
    SuiteEvaluation evaluation;
    evaluation.tasks = std::move(tasks);
    std::vector<const EpisodeResult*> every;
    for (TaskEvaluation& te : evaluation.tasks) {
        std::vector<const EpisodeResult*> episodes;
        for (const EpisodeResult& e : te.episodes) episodes.push_back(&e);
        te.stats = rollout_stats(episodes);
        every.insert(every.end(), episodes.begin(), episodes.end());
    }
    evaluation.stats = rollout_stats(every);
    return evaluation;
}

SuiteEvaluation evaluate_suite(const Suite& suite, Env& env, const std::vector<int>& tasks, const std::vector<uint64_t>& seeds,
                               const PolicyMaker& make_policy, const EpisodeStepObserver& on_step,
                               const EpisodeEndObserver& on_end) {
    std::vector<TaskEvaluation> evaluated;
    for (int t : tasks) {
        const Task& task = suite.tasks.at(static_cast<size_t>(t));
        TaskEvaluation& task_evaluation = evaluated.emplace_back();
        task_evaluation.task = t;
        for (uint64_t seed : seeds) {
            StepObserver observe;
            if (on_step) observe = [&](const Observation& o, const Action& a) { on_step(task, seed, o, a); };
            task_evaluation.episodes.push_back(run_episode(suite, task, env, seed, make_policy(task, seed), observe));
            if (on_end) on_end(task, seed, task_evaluation.episodes.back());
        }
    }
    return suite_evaluation(std::move(evaluated));
}

nlohmann::ordered_json observation_json(const Observation& o) {
    nlohmann::ordered_json objects = nlohmann::ordered_json::object();
    for (const ObjectPose& p : o.objects) objects[p.name] = {{"pos", p.pos}, {"quat", p.quat}};
    return {{"ee_pos", o.ee_pos}, {"ee_vel", o.ee_vel}, {"gripper_opening", o.gripper_opening},
            {"ee_height", o.ee_height}, {"speed_cm_s", o.speed_cm_s}, {"objects", objects}};
}

std::string demonstration_line(const Suite& suite, const Task& task, uint64_t seed, const Observation& observation,
                               const Action& action) {
    const nlohmann::ordered_json line = {{"suite", suite.name},
                                         {"task", task.name},
                                         {"seed", seed},
                                         {"step", observation.step},
                                         {"instruction", task.instruction},
                                         {"observation", observation_json(observation)},
                                         {"action", {action.dx, action.dy, action.dz, action.gripper}}};
    return line.dump() + "\n";
}

}  // namespace interp::sim
