#include "src/steer/selection.h"

#include "interp/neuron-hook.h"

namespace interp::steer {

SteerSet steer_set_read(const std::string& path, const vla::PolicyModel& model) {
    return {path, neuron_set_ids(neuron_set_read(path), path, model.checkpoint())};
}

std::vector<int> selected_tasks(const std::string& task, const sim::Suite& suite) {
    if (!task.empty()) return {suite.task_index(task)};
    std::vector<int> tasks;
    for (size_t i = 0; i < suite.tasks.size(); ++i) tasks.push_back(static_cast<int>(i));
    return tasks;
}

}  // namespace interp::steer
