// Demonstrations for behaviour cloning: the scripted expert acting in the suites on training seeds,
// with DART's noise injection (Laskey et al. 2017): the action the env executes is the expert's
// plus Gaussian noise on the motion, while the label is the expert's clean action in the state the
// noise led to, so the data covers the small drifts a learned policy makes and how to recover.
// Only episodes the expert still completes are kept.
//
// Seeds: 0-49 are the suites' evaluation seeds and 50-999 are reserved; demonstrations use 1000
// and up, and collect_demos refuses anything lower.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "src/vla/grammar.h"
#include "src/vla/observation.h"

namespace interp::vla {

inline constexpr uint64_t kFirstTrainingSeed = 1000;

struct DemoParams {
    std::vector<std::string> suites = {"spatial", "object", "goal", "long"};  // names or suite files (sim::Suite::open)
    int64_t episodes_per_task = 30;                   // seeds first_seed, first_seed + 1, ...
    uint64_t first_seed = kFirstTrainingSeed;
    std::vector<double> noise = {0.0, 0.002, 0.004};  // m per step, per episode, cycled over the seeds
    int threads = 1;
};

struct DemoTask {
    std::string suite, name, instruction;
};

// Samples in episode order (suite, task, seed, step), the same for any thread count.
struct Demos {
    std::vector<DemoTask> tasks;
    std::vector<int32_t> task;        // per sample: index into tasks
    std::vector<float> observations;  // per sample: layout.slots * layout.dim() prefix values
    std::vector<float> labels;        // per sample: every slot's label, slot after slot
    int64_t episodes = 0, kept = 0;   // episodes run, and kept because the expert succeeded

    int64_t size() const { return static_cast<int64_t>(task.size()); }
};

// Called after each episode with the number done so far (from any thread, one at a time).
using DemoProgress = std::function<void(int64_t done, int64_t total)>;

// Runs the expert on every task of the suites and turns each step into a sample. Throws Error for
// a seed below kFirstTrainingSeed or a suite whose scene the layout does not cover.
Demos collect_demos(const DemoParams& params, const ObservationLayout& layout, const Grammar& grammar,
                    const DemoProgress& progress = {});

// The number of label values per sample: the sum of the slots' word counts.
int64_t label_width(const Grammar& grammar);

}  // namespace interp::vla
