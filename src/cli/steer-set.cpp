#include "cli/steer-set.h"

#include "interp/neuron-hook.h"

namespace interp::cli {

std::vector<std::pair<int64_t, int64_t>> SteerSet::pairs() const {
    std::vector<std::pair<int64_t, int64_t>> out;
    for (size_t i = 0; i < neurons.size(); ++i) out.emplace_back(layers[i], neurons[i]);
    return out;
}

SteerSet steer_set_read(const std::string& path, const vla::VlaModel& model) {
    const FfnHook hook = ffn_hook_from_set(neuron_set_read(path), path, model.checkpoint(), HookMode::replace, 0);
    return {path, hook.layers, hook.neurons};
}

std::vector<int> selected_tasks(const std::string& task, const sim::Suite& suite) {
    if (!task.empty()) return {suite.task_index(task)};
    std::vector<int> tasks;
    for (size_t i = 0; i < suite.tasks.size(); ++i) tasks.push_back(static_cast<int>(i));
    return tasks;
}

}  // namespace interp::cli
