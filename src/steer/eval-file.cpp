#include "src/steer/eval-file.h"

#include "src/core/json-file.h"
#include "src/core/provenance.h"

#include <algorithm>
#include <charconv>

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

Json pair_json(const Interval& i) { return Json::array({i.lo, i.hi}); }

void add_summary(Json& out, const MetricsSummary& s) {
    out["episodes"] = s.episodes;
    for (int m = 0; m < kMetricCount; ++m) {
        const std::string key = metric_info(static_cast<Metric>(m)).key;
        out[key] = s.values[m].mean;
        out[key + "_std"] = s.values[m].std;
        out[key + "_ci"] = pair_json(s.values[m].ci);
    }
}

void add_paired(Json& out, const SummaryRow& row) {
    if (row.pairs == 0) return;
    Json paired = {{"pairs", row.pairs}};
    for (int m = 0; m < kMetricCount; ++m) {
        const std::string key = metric_info(static_cast<Metric>(m)).key;
        paired[key] = row.paired.values[m].mean;
        paired[key + "_ci"] = pair_json(row.paired.values[m].ci);
    }
    out["vs_unsteered"] = std::move(paired);
}

Json metrics_json(const EpisodeMetrics& m) {
    Json out = Json::object();
    for (int i = 0; i < kMetricCount; ++i) {
        const Metric metric = static_cast<Metric>(i);
        if (metric == Metric::success) out["success"] = m.success();
        else out[metric_info(metric).key] = m[metric];
    }
    return out;
}

// Steps of 3 values as [[x, y, z], ...].
Json triples(const std::vector<double>& xyz) {
    Json out = Json::array();
    for (size_t t = 0; t + 2 < xyz.size(); t += 3) out.push_back({xyz[t], xyz[t + 1], xyz[t + 2]});
    return out;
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

}  // namespace

Json eval_episode_json(const EvalInfo& info, const MethodRun& run, const SteeredEpisode& e) {
    Json trace = {{"height_m", e.height_m},
                  {"speed_cm_s", e.speed_cm_s},
                  {"position_m", triples(e.position_m)},
                  {"command_m", triples(e.command_m)}};
    if (info.hook_effect) trace["hook_effect_m"] = triples(e.hook_effect_m);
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
                {"method", run.method}};
    if (run.control >= 0) out["control"] = run.control;
    out.update(Json{{"success", e.success},
                {"steps", e.steps},
                {"metrics", metrics_json(episode_metrics(e))},
                {"channels", std::move(channels)}});
    out["trace"] = std::move(trace);
    return out;
}

SteerPlan eval_plan(const EvalInfo& info, const std::vector<ControllerMaker>& makers, int control) {
    SteerPlan plan;
    plan.measure_hook_effect = info.hook_effect;
    for (size_t i = 0; i < info.sets.size(); ++i)
        plan.channels.push_back({info.sets[i].quantity, control >= 0 && i == 0 ? info.controls.at(control) : info.sets[i].neurons, makers.at(i)});
    return plan;
}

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

std::vector<EpisodeRecord> episode_records(const std::vector<MethodRun>& runs) {
    std::vector<EpisodeRecord> out;
    for (const MethodRun& run : runs)
        for (const SteeredEpisode& e : run.episodes)
            out.push_back({run.suite->name, run.method, run.suite->tasks[e.task].name, run.control, e.task, e.seed, episode_metrics(e)});
    return out;
}

void eval_set_summary(Json& eval, const std::vector<EpisodeRecord>& episodes) {
    const std::vector<SummaryRow> rows = summarize_episodes(episodes, true);
    Json summary = Json::array();
    for (const SummaryRow& row : rows) {
        Json r = row.task < 0 ? Json{{"suite", row.suite}, {"method", row.method}} : Json{{"task", row.task}, {"name", row.task_name}};
        if (row.task < 0 && row.control >= 0) r["control"] = row.control;
        add_summary(r, row.metrics);
        add_paired(r, row);
        if (row.task < 0) {
            r["tasks"] = Json::array();
            summary.push_back(std::move(r));
        } else {
            summary.back()["tasks"].push_back(std::move(r));
        }
    }
    eval["summary"] = std::move(summary);
    const std::vector<NullComparison> null = compare_to_controls(rows);
    if (null.empty()) return;
    Json out = Json::array();
    for (const NullComparison& c : null)
        out.push_back({{"suite", c.suite},
                       {"method", c.method},
                       {"metric", metric_info(c.metric).key},
                       {"paired", c.paired},
                       {"set_effect", c.set_effect},
                       {"null_effects", c.null_effects},
                       {"rank", c.rank},
                       {"p_upper", c.p_upper},
                       {"p_lower", c.p_lower}});
    eval["null"] = std::move(out);
}

nlohmann::ordered_json eval_json(const EvalInfo& info, const std::vector<MethodRun>& runs) {
    Json concepts = Json::array(), sets = Json::array();
    auto neurons_json = [](const std::vector<model::NeuronId>& ids) {
        Json neurons = Json::array();
        for (const model::NeuronId& n : ids) neurons.push_back({n.layer, n.index});
        return neurons;
    };
    for (const SetInfo& s : info.sets) {
        concepts.push_back(concept_name(s.quantity));
        sets.push_back({{"concept", concept_name(s.quantity)}, {"path", s.path}, {"neurons", neurons_json(s.neurons)}});
    }
    Json out = {{"schema", "interp.eval/1"},
                {"provenance", provenance_json(this_run())},
                {"concept", concepts.empty() ? "height" : concepts.front().get<std::string>()},
                {"concepts", concepts},
                {"dt_s", kStepSeconds},
                {"height_threshold_m", kHeightThreshold},
                {"sat_threshold_cm_s", kSatThresholdCmS},
                {"warmup_steps", kWarmupSteps},
                {"bootstrap",
                 {{"method", "percentile"},
                  {"resamples", kSummaryBootstrap.resamples},
                  {"level", kSummaryBootstrap.level},
                  {"seed", kSummaryBootstrap.seed}}},
                {"policy", {{"folder", info.policy_folder}, {"fingerprint", info.policy_fingerprint}}}};
    if (!info.openvla.unnorm_key.empty()) out["policy"]["unnorm_key"] = info.openvla.unnorm_key;
    if (info.openvla.center_crop) out["policy"]["center_crop"] = true;
    if (info.openvla.activations != model::Activations::f32)
        out["policy"]["activations"] = model::activations_name(info.openvla.activations);
    if (!info.suite_file.empty()) out["suite_file"] = info.suite_file;
    out["sets"] = std::move(sets);
    Json methods = Json::array();
    for (const MethodSpec& m : info.methods) {
        Json controllers = Json::array();
        for (const ControllerSpec& c : m.controllers) controllers.push_back(controller_spec_json(c));
        methods.push_back({{"method", m.method}, {"controllers", std::move(controllers)}});
    }
    if (!methods.empty()) out["methods"] = std::move(methods);
    if (!info.controls.empty()) {
        Json controls = Json::array();
        for (const auto& c : info.controls) controls.push_back(neurons_json(c));
        out["controls"] = {{"seed", info.controls_seed}, {"sets", std::move(controls)}};
    }
    if (!info.seeds.empty())
        out["seeds"] = {{"first", info.seeds.front()}, {"last", info.seeds.back()}, {"count", info.seeds.size()}};
    out["hook_effect"] = info.hook_effect;
    eval_set_summary(out, episode_records(runs));
    if (info.timings)
        for (Json& row : out["summary"])
            for (const MethodRun& run : runs)
                if (run.suite->name == row["suite"] && run.method == row["method"] && run.control == row.value("control", -1)) {
                    const TimeSplit t = time_split(run.episodes);
                    row["timing_ms_per_step"] = {{"policy", t.policy_ms}, {"controller", t.controller_ms}, {"sim", t.sim_ms}};
                }
    Json episodes = Json::array();
    for (const MethodRun& run : runs)
        for (const SteeredEpisode& e : run.episodes) {
            Json episode = eval_episode_json(info, run, e);
            if (info.timings) {
                // Before the trace, where the file has always had it.
                Json trace = std::move(episode["trace"]);
                episode.erase("trace");
                episode["timing_s"] = {{"policy", e.times.policy_s}, {"controller", e.times.controller_s}, {"sim", e.times.sim_s}};
                episode["trace"] = std::move(trace);
            }
            episodes.push_back(std::move(episode));
        }
    out["episodes"] = std::move(episodes);
    return out;
}

void eval_write(const std::string& path, const nlohmann::ordered_json& eval) { json_write_file(path, eval, -1); }

}  // namespace interp::steer
