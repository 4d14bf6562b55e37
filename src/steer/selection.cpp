#include "src/steer/selection.h"

#include <algorithm>
#include <map>
#include <random>
#include <set>

#include "interp/neuron-hook.h"
#include "src/core/error.h"

namespace interp::steer {

SteerSet steer_set_read(const std::string& path, const vla::PolicyModel& model) {
    return {path, neuron_set_ids(neuron_set_read(path), path, model.checkpoint())};
}

std::vector<std::vector<model::NeuronId>> draw_control_sets(const std::vector<model::NeuronId>& set, int64_t d_ff, int count,
                                                            uint64_t seed) {
    std::map<int64_t, int64_t> per_layer;  // layer -> the set's neurons there
    const std::set<model::NeuronId> members(set.begin(), set.end());
    for (const model::NeuronId& n : members) ++per_layer[n.layer];
    for (const auto& [layer, k] : per_layer)
        if (d_ff - k < k)
            fail("controls: layer ", layer, " has ", d_ff - k, " neurons outside the set, too few for a random set of ", k);
    std::mt19937_64 rng(seed);
    std::vector<std::vector<model::NeuronId>> out(count);
    for (std::vector<model::NeuronId>& control : out) {
        std::set<model::NeuronId> drawn;
        for (const auto& [layer, k] : per_layer)
            for (int64_t have = 0; have < k;) {
                const model::NeuronId n{layer, static_cast<int64_t>((static_cast<unsigned __int128>(rng()) * d_ff) >> 64)};
                if (!members.count(n) && drawn.insert(n).second) ++have;
            }
        control.assign(drawn.begin(), drawn.end());
    }
    return out;
}

std::vector<int> selected_tasks(const std::string& task, const sim::Suite& suite) {
    if (!task.empty()) return {suite.task_index(task)};
    std::vector<int> tasks;
    for (size_t i = 0; i < suite.tasks.size(); ++i) tasks.push_back(static_cast<int>(i));
    return tasks;
}

}  // namespace interp::steer
