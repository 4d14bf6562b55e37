#include "src/steer/eval-file.h"

#include "src/core/json-file.h"

#include <algorithm>
#include <charconv>

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

void add_summary(Json& out, const MetricsSummary& s) {
    out["episodes"] = s.episodes;
    out["success_rate"] = s.success_rate;
    auto both = [&](const char* name, const MeanStd& v) {
        out[name] = v.mean;
        out[std::string(name) + "_std"] = v.std;
    };
    both("height_mean", s.height_mean);
    both("height_p95", s.height_p95);
    both("aat", s.aat);
    both("speed_mean", s.speed_mean);
    both("sat", s.sat);
}

Json metrics_json(const EpisodeMetrics& m) {
    return {{"height_mean", m.height_mean}, {"height_p95", m.height_p95}, {"aat", m.aat},
            {"speed_mean", m.speed_mean},   {"sat", m.sat},               {"success", m.success}};
}

// A float as the double its shortest decimal form reads as, so that the file shows 0.7125007, not
// the float's exact binary value 0.7125006914138794.
double short_float(float x) {
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, x).ptr;
    double d = 0;
    std::from_chars(buf, end, d);
    return d;
}

// Per step, the values of every channel's neurons, channel after channel.
Json per_neuron(const SteeredEpisode& e, std::vector<float> ChannelTrace::*field) {
    Json steps = Json::array();
    for (int t = 0; t < e.execution_steps(); ++t) {
        Json row = Json::array();
        for (const ChannelTrace& c : e.channels) {
            const std::vector<float>& v = c.*field;
            const size_t n = v.size() / e.execution_steps();
            for (size_t i = 0; i < n; ++i) row.push_back(short_float(v[t * n + i]));
        }
        steps.push_back(std::move(row));
    }
    return steps;
}

Json episode_json(const EvalInfo& info, const MethodRun& run, const SteeredEpisode& e) {
    Json trace = {{"height_m", e.height_m}, {"speed_cm_s", e.speed_cm_s}};
    Json alpha = Json::array();
    if (!e.channels.empty()) {
        const ChannelTrace& first = e.channels.front();
        const size_t n = e.execution_steps() ? first.alpha.size() / e.execution_steps() : 0;
        for (int t = 0; t < e.execution_steps(); ++t) {
            double sum = 0;
            for (size_t i = 0; i < n; ++i) sum += first.alpha[t * n + i];
            alpha.push_back(short_float(n ? static_cast<float>(sum / n) : 0.0f));
        }
    }
    trace["alpha"] = std::move(alpha);
    trace["alpha_neurons"] = per_neuron(e, &ChannelTrace::alpha);
    trace["activations"] = per_neuron(e, &ChannelTrace::activations);
    Json channels = Json::array();
    for (size_t c = 0; c < e.channels.size(); ++c)
        channels.push_back({{"concept", concept_name(info.sets.at(c).quantity)},
                            {"first_value", e.channels[c].first_value},
                            {"target", e.channels[c].target}});
    Json out = {{"suite", run.suite->name},
                {"task", e.task},
                {"task_name", run.suite->tasks[e.task].name},
                {"seed", e.seed},
                {"method", run.method},
                {"success", e.success},
                {"steps", e.steps},
                {"metrics", metrics_json(episode_metrics(e))},
                {"channels", std::move(channels)}};
    if (info.timings)
        out["timing_s"] = {{"policy", e.times.policy_s}, {"controller", e.times.controller_s}, {"sim", e.times.sim_s}};
    out["trace"] = std::move(trace);
    return out;
}

}  // namespace

TimeSplit time_split(const std::vector<SteeredEpisode>& episodes) {
    TimeSplit s;
    for (const SteeredEpisode& e : episodes) {
        s.policy_ms += 1e3 * e.times.policy_s;
        s.controller_ms += 1e3 * e.times.controller_s;
        s.sim_ms += 1e3 * e.times.sim_s;
        s.steps += e.execution_steps();
    }
    if (s.steps > 0) s.policy_ms /= s.steps, s.controller_ms /= s.steps, s.sim_ms /= s.steps;
    return s;
}

MetricsSummary summarize_run(const MethodRun& run, int task) {
    std::vector<EpisodeMetrics> metrics;
    for (const SteeredEpisode& e : run.episodes)
        if (task < 0 || e.task == task) metrics.push_back(episode_metrics(e));
    return summarize(metrics);
}

nlohmann::ordered_json eval_json(const EvalInfo& info, const std::vector<MethodRun>& runs) {
    Json concepts = Json::array(), sets = Json::array();
    for (const SetInfo& s : info.sets) {
        concepts.push_back(concept_name(s.quantity));
        Json neurons = Json::array();
        for (const model::NeuronId& n : s.neurons) neurons.push_back({n.layer, n.index});
        sets.push_back({{"concept", concept_name(s.quantity)}, {"path", s.path}, {"neurons", std::move(neurons)}});
    }
    Json out = {{"schema", "interp.eval/1"},
                {"concept", concepts.empty() ? "height" : concepts.front().get<std::string>()},
                {"concepts", concepts},
                {"dt_s", kStepSeconds},
                {"height_threshold_m", kHeightThreshold},
                {"sat_threshold_cm_s", kSatThresholdCmS},
                {"warmup_steps", kWarmupSteps},
                {"policy", {{"folder", info.policy_folder}, {"fingerprint", info.policy_fingerprint}}},
                {"sets", std::move(sets)}};
    if (!info.seeds.empty())
        out["seeds"] = {{"first", info.seeds.front()}, {"last", info.seeds.back()}, {"count", info.seeds.size()}};
    Json summary = Json::array();
    for (const MethodRun& run : runs) {
        Json s = {{"suite", run.suite->name}, {"method", run.method}};
        add_summary(s, summarize_run(run));
        if (info.timings) {
            const TimeSplit t = time_split(run.episodes);
            s["timing_ms_per_step"] = {{"policy", t.policy_ms}, {"controller", t.controller_ms}, {"sim", t.sim_ms}};
        }
        Json tasks = Json::array();
        std::vector<int> seen;
        for (const SteeredEpisode& e : run.episodes) {
            if (std::find(seen.begin(), seen.end(), e.task) != seen.end()) continue;
            seen.push_back(e.task);
            Json task = {{"task", e.task}, {"name", run.suite->tasks[e.task].name}};
            add_summary(task, summarize_run(run, e.task));
            tasks.push_back(std::move(task));
        }
        s["tasks"] = std::move(tasks);
        summary.push_back(std::move(s));
    }
    out["summary"] = std::move(summary);
    Json episodes = Json::array();
    for (const MethodRun& run : runs)
        for (const SteeredEpisode& e : run.episodes) episodes.push_back(episode_json(info, run, e));
    out["episodes"] = std::move(episodes);
    return out;
}

void eval_write(const std::string& path, const nlohmann::ordered_json& eval) { json_write_file(path, eval, -1); }

}  // namespace interp::steer
