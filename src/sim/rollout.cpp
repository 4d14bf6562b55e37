// The episode loop and the demonstration records.
#include "sim/rollout.h"

namespace interp::sim {

EpisodeResult run_episode(const Suite& suite, const Task& task, Env& env, uint64_t seed, const Policy& policy,
                          const StepObserver& on_step) {
    task_reset(task, suite, env, seed);
    EpisodeResult result;
    while (result.steps() < suite.max_steps) {
        const Observation observation = env.observe();
        const Action action = policy(observation);
        if (on_step) on_step(observation, action);
        result.trace.push_back({observation.ee_height, observation.speed_cm_s, action});
        env.step(action);
        if (task_success(task, env)) {
            result.success = true;
            break;
        }
    }
    return result;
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
