#include "src/steer/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "src/core/error.h"
#include "src/core/threads.h"
#include "src/dist/cluster.h"
#include "src/dist/wire.h"
#include "src/model/ffn-hook.h"
#include "src/sim/rollout.h"

namespace interp::steer {

std::optional<SteerConcept> concept_from_name(std::string_view name) {
    if (name == "height") return SteerConcept::height;
    if (name == "speed") return SteerConcept::speed;
    return std::nullopt;
}

const char* concept_name(SteerConcept quantity) { return quantity == SteerConcept::height ? "height" : "speed"; }

double concept_value(SteerConcept quantity, const sim::Observation& observation) {
    return quantity == SteerConcept::height ? observation.ee_height : observation.speed_cm_s;
}

double concept_target(SteerConcept quantity, double first_value) {
    return quantity == SteerConcept::height ? kHeightTargetFactor * first_value : kSpeedTargetCmS;
}

namespace {

using Clock = std::chrono::steady_clock;

// Traces keep micrometres and 1e-4 cm/s: far below what the metrics resolve, and the eval file
// stays a fraction of the size full doubles would make it (the metrics are computed from the
// rounded values, so a file's summary and a report recomputed from its traces agree).
double rounded(double x, double scale) { return std::round(x * scale) / scale; }

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Every channel's neurons in one hook, channel after channel; `offsets` says where each begins.
model::FfnHook combined_hook(const std::vector<Channel>& channels, std::vector<size_t>& offsets) {
    std::vector<model::NeuronId> neurons;
    for (const Channel& c : channels) {
        offsets.push_back(neurons.size());
        neurons.insert(neurons.end(), c.neurons.begin(), c.neurons.end());
    }
    offsets.push_back(neurons.size());
    return model::ffn_hook_make(neurons, model::HookMode::none, 0.0f, true);  // the mode is set step by step
}

}  // namespace

SteeredEpisode run_steered_episode(const vla::PolicyModel& model, const sim::Suite& suite, int task, uint64_t seed,
                                   sim::Env& env, const SteerPlan& plan, const std::vector<Controller*>& controllers,
                                   const std::function<void()>& on_step) {
    const std::vector<Channel>& channels = plan.channels;
    if (controllers.size() != channels.size()) fail("steer: ", controllers.size(), " controllers for ", channels.size(), " channels");
    const sim::Task& t = suite.tasks.at(task);
    SteeredEpisode ep;
    ep.task = task;
    ep.seed = seed;
    ep.channels.resize(channels.size());
    for (Controller* c : controllers) c->reset();

    const std::unique_ptr<vla::PolicyRun> run = model.start(t.instruction);
    vla::PolicyRun& policy = *run;
    std::vector<size_t> offsets;
    policy.hook() = combined_hook(channels, offsets);
    const int horizon = std::max(1, suite.max_steps - kWarmupSteps);
    Clock::time_point last_end{};
    // Channel c's neurons as the last forward recorded them, before the hook acted (zeros before
    // the first forward).
    auto recorded_of = [&](size_t c) {
        const std::vector<float>& recorded = policy.state().recorded;
        std::vector<float> seen(offsets[c + 1] - offsets[c], 0.0f);
        if (recorded.size() == offsets.back()) std::copy_n(recorded.begin() + offsets[c], seen.size(), seen.begin());
        return seen;
    };

    auto act = [&](const sim::Observation& observation) -> sim::Action {
        const Clock::time_point start = Clock::now();
        const int step = observation.step - kWarmupSteps;
        if (step >= 0) {
            if (step > 0) ep.times.sim_s += seconds(last_end, start);
            ep.height_m.push_back(rounded(observation.ee_height, 1e6));
            ep.speed_cm_s.push_back(rounded(observation.speed_cm_s, 1e4));
            for (double x : observation.ee_pos) ep.position_m.push_back(rounded(x, 1e6));
            model::FfnHook& hook = policy.hook();
            int steering = 0;
            for (size_t c = 0; c < channels.size(); ++c) {
                ChannelTrace& trace = ep.channels[c];
                const double value = concept_value(channels[c].quantity, observation);
                if (step == 0) trace.first_value = value, trace.target = concept_target(channels[c].quantity, value);
                const size_t begin = offsets[c], n = offsets[c + 1] - offsets[c];
                const std::vector<float> seen = recorded_of(c);
                std::span<float> alpha(hook.alpha.data() + begin, n);
                const bool steers = controllers[c]->control({value, trace.target, seen, step, horizon}, alpha);
                if (!steers) std::fill(alpha.begin(), alpha.end(), 0.0f);
                steering += steers;
                trace.alpha.insert(trace.alpha.end(), alpha.begin(), alpha.end());
                trace.activations.insert(trace.activations.end(), seen.begin(), seen.end());
                trace.steered.push_back(steers);
            }
            // One hook mode for every neuron: a channel left alone beside a steered one would
            // need a per-neuron "leave it" the engine does not have.
            if (steering != 0 && steering != static_cast<int>(channels.size()))
                fail("steer: one channel steers while another does not; 'none' cannot be combined with another controller");
            hook.mode = steering ? model::HookMode::replace : model::HookMode::none;
        }
        const Clock::time_point controlled = Clock::now();
        // The probe's forward passes are neither the controller's time nor the policy's: an
        // unmeasured episode has none.
        const bool probe = step >= 0 && plan.measure_hook_effect && policy.hook().mode != model::HookMode::none;
        const sim::Action unhooked = probe ? policy.act_unhooked(observation, env) : sim::Action{};
        const Clock::time_point probed = Clock::now();
        const sim::Action action = policy.act(observation, env);
        last_end = Clock::now();
        if (step >= 0) {
            ep.times.controller_s += seconds(start, controlled);
            ep.times.policy_s += seconds(probed, last_end);
            for (double x : {action.dx, action.dy, action.dz}) ep.command_m.push_back(rounded(x, 1e7));
            if (probe)
                for (double x : {action.dx - unhooked.dx, action.dy - unhooked.dy, action.dz - unhooked.dz})
                    ep.hook_effect_m.push_back(rounded(x, 1e7));
        }
        if (on_step) on_step();
        return action;
    };
    const sim::EpisodeResult result = sim::run_episode(suite, t, env, seed, act);
    ep.success = result.success;
    ep.steps = result.steps();
    const sim::Observation last = env.observe();
    for (size_t c = 0; c < channels.size(); ++c)
        controllers[c]->finish(
            {concept_value(channels[c].quantity, last), ep.channels[c].target, recorded_of(c), ep.execution_steps(), horizon},
            ep.success);
    return ep;
}

namespace {

// One episode in an Env and with controllers of its own.
SteeredEpisode run_keyed_episode(const vla::PolicyModel& model, const sim::Suite& suite, const EpisodeKey& key,
                                 const SteerPlan& plan, const std::function<void()>& on_step = {}) {
    const auto [task, seed] = key;
    sim::Env env(*suite.scene);
    std::vector<std::unique_ptr<Controller>> owned;
    std::vector<Controller*> controllers;
    for (const Channel& c : plan.channels) controllers.push_back(owned.emplace_back(c.make_controller(task, seed)).get());
    return run_steered_episode(model, suite, task, seed, env, plan, controllers, on_step);
}

}  // namespace

std::vector<SteeredEpisode> run_episodes(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<EpisodeKey>& keys,
                                         const SteerPlan& plan, int threads, const EpisodeDone& on_episode) {
    std::vector<SteeredEpisode> episodes(keys.size());
    parallel_for(static_cast<int64_t>(keys.size()), 1, threads, [&](int64_t j, int64_t) {
        episodes[j] = run_keyed_episode(model, suite, keys[j], plan);
        if (on_episode) on_episode(static_cast<size_t>(j), episodes[j]);
    });
    return episodes;
}

namespace {

std::string pack(const SteeredEpisode& e) {
    dist::Packer out;
    out.put(e.task).put(e.seed).put(e.success).put(e.steps).put(e.height_m).put(e.speed_cm_s).put(e.times);
    out.put(e.position_m).put(e.command_m).put(e.hook_effect_m);
    out.put<uint64_t>(e.channels.size());
    for (const ChannelTrace& c : e.channels) out.put(c.first_value).put(c.target).put(c.alpha).put(c.activations).put(c.steered);
    return out.take();
}

SteeredEpisode unpack(const std::string& bytes) {
    dist::Unpacker in(bytes);
    SteeredEpisode e;
    in.get(e.task), in.get(e.seed), in.get(e.success), in.get(e.steps), in.get(e.height_m), in.get(e.speed_cm_s), in.get(e.times);
    in.get(e.position_m), in.get(e.command_m), in.get(e.hook_effect_m);
    e.channels.resize(in.get<uint64_t>());
    for (ChannelTrace& c : e.channels) in.get(c.first_value), in.get(c.target), in.get(c.alpha), in.get(c.activations), in.get(c.steered);
    return e;
}

}  // namespace

std::vector<SteeredEpisode> run_episodes_on_ranks(const vla::PolicyModel& model, const sim::Suite& suite,
                                                  const std::vector<EpisodeKey>& keys, const SteerPlan& plan, int threads,
                                                  UnitProgress* progress, uint64_t first_unit) {
    std::vector<SteeredEpisode> episodes(dist::is_root() ? keys.size() : 0);
    dist::gather_units(
        static_cast<int64_t>(keys.size()), threads,
        [&](int64_t j) {
            return pack(run_keyed_episode(model, suite, keys[j], plan, [&, j] {
                if (progress) progress->step(first_unit + static_cast<uint64_t>(j));
            }));
        },
        [&](int64_t unit, std::string&& bytes) {
            episodes[unit] = unpack(bytes);
            if (progress) progress->done(first_unit + static_cast<uint64_t>(unit));
        });
    return episodes;
}

std::vector<SteeredEpisode> evaluate_steering(const vla::PolicyModel& model, const sim::Suite& suite,
                                              const std::vector<int>& tasks, const std::vector<uint64_t>& seeds,
                                              const SteerPlan& plan, int threads, UnitProgress* progress, uint64_t first_unit) {
    std::vector<EpisodeKey> keys;
    for (int task : tasks)
        for (uint64_t seed : seeds) keys.emplace_back(task, seed);
    return run_episodes_on_ranks(model, suite, keys, plan, threads, progress, first_unit);
}

EpisodeMetrics episode_metrics(const SteeredEpisode& episode) {
    EpisodeMetrics m = episode_metrics(episode.height_m, episode.speed_cm_s, episode.success, kStepSeconds, kHeightThreshold);
    add_axis_metrics(m, episode.position_m, episode.command_m, episode.hook_effect_m);
    return m;
}

}  // namespace interp::steer
