// Expert demonstrations with DART noise (see demos.h).
#include "src/vla/demos.h"

#include <algorithm>
#include <memory>
#include <mutex>

#include "src/core/error.h"
#include "src/core/threads.h"
#include "src/sim/expert.h"
#include "src/sim/rollout.h"

namespace interp::vla {

namespace {

struct Episode {
    size_t suite = 0;
    int task = 0;
    uint64_t seed = 0;
    double noise = 0;
};

struct EpisodeSamples {
    bool success = false;
    std::vector<float> observations, labels;
    int64_t steps = 0;
};

EpisodeSamples run_demo(const sim::Suite& suite, const Episode& e, sim::Env& env, const ObservationLayout& layout,
                        const Grammar& grammar) {
    const sim::Task& task = suite.tasks[static_cast<size_t>(e.task)];
    // The expert adds the noise itself (it also widens its waypoint tolerance by it); its stream
    // depends on the episode only, so any thread draws the same numbers.
    sim::ExpertParams params;
    params.noise = e.noise;
    params.seed = e.seed * 1000003u + static_cast<uint64_t>(e.task) * 7919u + e.suite;
    sim::Expert expert(task, params);
    const int64_t per_sample = layout.slots * layout.dim();
    EpisodeSamples out;
    sim::Action previous;  // no motion, gripper open: what the env did before the first step
    const sim::Policy policy = [&](const sim::Observation& o) {
        sim::Action executed = expert.act(env);
        out.observations.resize(out.observations.size() + per_sample);
        encode_observation(layout, o, previous, out.observations.data() + out.observations.size() - per_sample);
        for (const SlotLabel& slot : action_labels(grammar, expert.clean_action()))
            for (double p : slot) out.labels.push_back(static_cast<float>(p));
        executed.dx = std::clamp(executed.dx, -sim::kMaxStep, sim::kMaxStep);
        executed.dy = std::clamp(executed.dy, -sim::kMaxStep, sim::kMaxStep);
        executed.dz = std::clamp(executed.dz, -sim::kMaxStep, sim::kMaxStep);
        previous = executed;
        ++out.steps;
        return executed;
    };
    out.success = sim::run_episode(suite, task, env, e.seed, policy).success;
    return out;
}

}  // namespace

int64_t label_width(const Grammar& grammar) {
    int64_t n = 0;
    for (const Slot& s : grammar.slots) n += static_cast<int64_t>(s.words.size());
    return n;
}

Demos collect_demos(const DemoParams& params, const ObservationLayout& layout, const Grammar& grammar,
                    const DemoProgress& progress) {
    if (params.first_seed < kFirstTrainingSeed)
        fail("demonstrations: first seed ", params.first_seed, " is below ", kFirstTrainingSeed,
             " (seeds 0-49 are for evaluation, 50-999 reserved)");
    if (params.noise.empty()) fail("demonstrations: no noise levels given (0 for none)");
    Demos demos;
    std::vector<sim::Suite> suites;
    std::vector<Episode> episodes;
    for (const std::string& name : params.suites) {
        sim::Suite& suite = suites.emplace_back(sim::Suite::open(name));
        layout_check(layout, *suite.scene, cat("suite ", name));
        for (size_t t = 0; t < suite.tasks.size(); ++t) {
            demos.tasks.push_back({suite.name, suite.tasks[t].name, suite.tasks[t].instruction});
            for (int64_t k = 0; k < params.episodes_per_task; ++k)
                episodes.push_back({suites.size() - 1, static_cast<int>(t), params.first_seed + static_cast<uint64_t>(k),
                                    params.noise[static_cast<size_t>(k) % params.noise.size()]});
        }
    }
    std::vector<EpisodeSamples> results(episodes.size());
    std::mutex mutex;
    int64_t done = 0;
    // One env per suite per block of episodes; a block is whole episodes, computed the same by any thread.
    parallel_for(static_cast<int64_t>(episodes.size()), 4, params.threads, [&](int64_t begin, int64_t end) {
        std::vector<std::unique_ptr<sim::Env>> envs(suites.size());
        for (int64_t i = begin; i < end; ++i) {
            const Episode& e = episodes[static_cast<size_t>(i)];
            if (!envs[e.suite]) envs[e.suite] = std::make_unique<sim::Env>(*suites[e.suite].scene);
            results[static_cast<size_t>(i)] = run_demo(suites[e.suite], e, *envs[e.suite], layout, grammar);
            if (progress) {
                std::lock_guard<std::mutex> lock(mutex);
                progress(++done, static_cast<int64_t>(episodes.size()));
            }
        }
    });
    size_t suite_first_task = 0;
    std::vector<size_t> first_task(suites.size());
    for (size_t s = 0; s < suites.size(); ++s) first_task[s] = suite_first_task, suite_first_task += suites[s].tasks.size();
    for (size_t i = 0; i < episodes.size(); ++i) {
        EpisodeSamples& r = results[i];
        demos.episodes += 1;
        if (!r.success) continue;
        demos.kept += 1;
        const int32_t task = static_cast<int32_t>(first_task[episodes[i].suite] + static_cast<size_t>(episodes[i].task));
        demos.task.insert(demos.task.end(), static_cast<size_t>(r.steps), task);
        demos.observations.insert(demos.observations.end(), r.observations.begin(), r.observations.end());
        demos.labels.insert(demos.labels.end(), r.labels.begin(), r.labels.end());
        r = {};
    }
    return demos;
}

}  // namespace interp::vla
