#include "src/steer/evidence.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/core/stats.h"
#include "src/dist/cluster.h"
#include "src/model/ffn-hook.h"
#include "src/sim/rollout.h"
#include "src/vla/policy-model.h"

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

// Values as the file holds them: rounded as eval's traces are, so that the text is short and
// the same on every machine that computes the same floats.
double rounded(double x, double scale) { return std::round(x * scale) / scale; }

// One episode, as its JSON text (the unit the ranks send). The steps that do not ask the model
// (OpenVLA's first kLiberoWaitSteps) are not recorded: the series start at `first_step`.
std::string episode_text(const vla::PolicyModel& model, const sim::Suite& suite, const EvidenceParams& p, int task, uint64_t seed) {
    const sim::Task& t = suite.tasks.at(task);
    sim::Env env(*suite.scene);
    const std::unique_ptr<vla::PolicyRun> run = model.start(t.instruction);
    run->hook() = model::ffn_hook_make(p.neurons, model::HookMode::none, 0.0f, true);
    Json phrase = Json::array(), command = Json::array(), height = Json::array(), speed = Json::array(), activations = Json::array();
    std::optional<int> first_step;
    const sim::EpisodeResult result = sim::run_episode(suite, t, env, seed, [&](const sim::Observation& observation) {
        const sim::Action action = run->act(observation, env);
        if (run->prompt_activations().empty()) {
            if (first_step) fail(model.dir(), ": step ", observation.step, " of ", t.name, " did not ask the model after step ", *first_step, " did");
            return action;
        }
        if (!first_step) first_step = observation.step;
        phrase.push_back(run->said());
        command.push_back({evidence_command(action.dx), evidence_command(action.dy), evidence_command(action.dz)});
        height.push_back(rounded(observation.ee_height, 1e6));
        speed.push_back(rounded(observation.speed_cm_s, 1e4));
        Json a = Json::array();
        for (float x : run->prompt_activations()) a.push_back(rounded(x, 1e5));
        activations.push_back(std::move(a));
        return action;
    });
    Json out = {{"task", task},
                {"task_name", t.name},
                {"instruction", t.instruction},
                {"seed", seed},
                {"success", result.success},
                {"first_step", first_step.value_or(0)},
                {"phrase", std::move(phrase)},
                {"command_m", std::move(command)},
                {"height_m", std::move(height)},
                {"speed_cm_s", std::move(speed)},
                {"activations", std::move(activations)}};
    return out.dump();
}

// Per neuron: distribution, correlations and the top-activating steps over every episode.
Json neuron_summaries(const vla::PolicyModel& model, const EvidenceParams& p, const Json& episodes) {
    const size_t n = p.neurons.size();
    std::vector<std::vector<double>> act(n);
    std::vector<double> cx, cy, cz, height, speed;
    struct StepRef {
        size_t episode, step;
    };
    std::vector<StepRef> refs;
    for (size_t e = 0; e < episodes.size(); ++e) {
        const Json& ep = episodes[e];
        for (size_t t = 0; t < ep["activations"].size(); ++t) {
            for (size_t i = 0; i < n; ++i) act[i].push_back(ep["activations"][t][i].get<double>());
            cx.push_back(ep["command_m"][t][0]), cy.push_back(ep["command_m"][t][1]), cz.push_back(ep["command_m"][t][2]);
            height.push_back(ep["height_m"][t]), speed.push_back(ep["speed_cm_s"][t]);
            refs.push_back({e, t});
        }
    }
    Json out = Json::array();
    for (size_t i = 0; i < n; ++i) {
        const std::vector<double>& a = act[i];
        const Histogram histogram = histogram_of(a, p.bins);
        // The top steps by activation, ties to the earlier step.
        std::vector<size_t> order(a.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = k;
        const size_t top = std::min<size_t>(p.top_steps, order.size());
        std::partial_sort(order.begin(), order.begin() + top, order.end(), [&](size_t x, size_t y) { return a[x] != a[y] ? a[x] > a[y] : x < y; });
        Json steps = Json::array();
        for (size_t k = 0; k < top; ++k) {
            const StepRef& r = refs[order[k]];
            const Json& ep = episodes[r.episode];
            steps.push_back({{"episode", r.episode}, {"step", ep["first_step"].get<size_t>() + r.step}, {"activation", a[order[k]]},
                             {"phrase", ep["phrase"][r.step]}, {"task", ep["task_name"]}});
        }
        const std::string word = i < p.words.size() ? p.words[i] : "";
        const double r[3] = {pearson(a, cx), pearson(a, cy), pearson(a, cz)};
        Json neuron = {{"layer", p.neurons[i].layer},
                       {"index", p.neurons[i].index},
                       {"word", word},
                       {"mean", mean_of(a)},
                       {"std", sample_std(a)},
                       {"min", histogram.lo},
                       {"max", histogram.hi},
                       {"histogram", {{"edges", histogram.edges}, {"counts", histogram.counts}}},
                       {"correlation",
                        {{"command_x", r[0]}, {"command_y", r[1]}, {"command_z", r[2]}, {"height", pearson(a, height)},
                         {"speed", pearson(a, speed)}}}};
        // The second opinion on the word: does the activation move with the command along it?
        if (const auto axis = model.word_axis(word)) {
            neuron["axis"] = std::string(1, "xyz"[axis->first]);
            neuron["axis_sign"] = axis->second;
            neuron["axis_correlation"] = axis->second * r[axis->first];
        }
        neuron["top_steps"] = std::move(steps);
        out.push_back(std::move(neuron));
    }
    return out;
}

}  // namespace

double evidence_command(double m_per_step) { return rounded(m_per_step, 1e7); }

nlohmann::ordered_json evidence_json(const vla::PolicyModel& model, const sim::Suite& suite, const EvidenceParams& p,
                                     const std::function<void()>& on_episode) {
    if (p.neurons.empty()) fail("evidence: no neurons to record");
    std::vector<std::pair<int, uint64_t>> keys;
    for (int task : p.tasks)
        for (uint64_t seed : p.seeds) keys.emplace_back(task, seed);
    std::vector<std::string> texts(dist::is_root() ? keys.size() : 0);
    dist::gather_units(
        static_cast<int64_t>(keys.size()), p.threads, [&](int64_t j) { return episode_text(model, suite, p, keys[j].first, keys[j].second); },
        [&](int64_t unit, std::string&& bytes) {
            texts[unit] = std::move(bytes);
            if (on_episode) on_episode();
        });
    if (!dist::is_root()) return nullptr;
    Json episodes = Json::array();
    for (const std::string& t : texts) episodes.push_back(Json::parse(t));
    Json out = {{"schema", "interp.evidence/1"},
                {"provenance", provenance_json(this_run())},
                {"policy", {{"folder", std::filesystem::absolute(model.dir()).lexically_normal().string()},
                            {"fingerprint", model.checkpoint().fingerprint()}}},
                {"source", p.source},
                {"suite", suite.name}};
    if (!p.suite_file.empty()) out["suite_file"] = std::filesystem::absolute(p.suite_file).lexically_normal().string();
    out["seeds"] = {{"first", p.seeds.front()}, {"last", p.seeds.back()}, {"count", p.seeds.size()}};
    out["position"] = "prompt end (where the first word or action token is predicted), before any hook";
    if (p.openvla)
        out["policy"]["openvla"] = {{"unnorm_key", p.openvla->unnorm_key},
                                    {"center_crop", p.openvla->center_crop},
                                    {"activations", model::activations_name(p.openvla->activations)}};
    out["neurons"] = neuron_summaries(model, p, episodes);
    out["episodes"] = std::move(episodes);
    return out;
}

}  // namespace interp::steer
