#include "src/steer/pid-tune.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "src/core/error.h"
#include "src/core/json-fields.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

// The concept's error scale s: a typical distance from the target.
double error_scale(SteerConcept quantity) { return quantity == SteerConcept::height ? 0.1 : 10.0; }

// A log-uniform draw in [lo, hi] from one 64-bit output.
double log_uniform(std::mt19937_64& rng, double lo, double hi) {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    return lo * std::pow(hi / lo, u);
}

std::vector<PidParams> candidate_gains(SteerConcept quantity, const PidTuneParams& p) {
    std::vector<PidParams> out;
    PidParams paper;
    paper.window = p.window, paper.hi = p.hi;
    out.push_back(paper);
    std::mt19937_64 rng(p.seed);
    const double s = error_scale(quantity);
    while (static_cast<int>(out.size()) < p.candidates) {
        PidParams g = paper;
        g.kp = log_uniform(rng, 0.05, 20) * p.hi / s;
        const bool integral = rng() % 4 != 0, derivative = rng() % 4 != 0;
        const double ai = log_uniform(rng, 0.01, 5), ad = log_uniform(rng, 0.01, 5);
        g.ki = integral ? ai * p.hi / (s * p.window) : 0.0;
        g.kd = derivative ? ad * p.hi / s : 0.0;
        out.push_back(g);
    }
    return out;
}

Json gains_json(const PidParams& g) {
    return {{"kp", g.kp}, {"ki", g.ki}, {"kd", g.kd}, {"window", g.window}, {"lo", g.lo}, {"hi", g.hi}};
}

}  // namespace

PidCandidate pid_objective(const std::vector<SteeredEpisode>& episodes, SteerConcept quantity) {
    PidCandidate c;
    for (const SteeredEpisode& e : episodes) {
        const std::vector<double>& values = quantity == SteerConcept::height ? e.height_m : e.speed_cm_s;
        const double target = e.channels.empty() ? 0.0 : e.channels[0].target;
        double error = 0;
        for (double v : values) error += std::abs(v - target);
        const double relative = values.empty() || target == 0 ? 1.0 : error / values.size() / std::abs(target);
        c.tracking_error += std::min(1.0, relative);
        c.success += e.success;
    }
    if (!episodes.empty()) c.tracking_error /= episodes.size(), c.success /= episodes.size();
    c.objective = c.success - c.tracking_error;
    return c;
}

PidTuning tune_pid(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<int>& tasks,
                   const std::vector<uint64_t>& seeds, SteerConcept quantity, const std::vector<model::NeuronId>& neurons,
                   const PidTuneParams& params, const std::function<void(const PidCandidate&)>& on_candidate,
                   UnitProgress* progress) {
    if (params.candidates < 1) fail("tune-pid: at least one candidate");
    PidTuning out;
    out.quantity = quantity;
    out.neurons = neurons;
    out.policy_fingerprint = model.checkpoint().fingerprint();
    out.suite = suite.name;
    out.task = tasks.size() == 1 ? suite.tasks[tasks[0]].name : "all";
    out.seeds = seeds;
    out.params = params;
    std::vector<EpisodeKey> keys;
    for (int task : tasks)
        for (uint64_t seed : seeds) keys.emplace_back(task, seed);
    out.episodes = static_cast<int>(keys.size());
    for (const PidParams& gains : candidate_gains(quantity, params)) {
        PidController check(gains);  // refuses a window or range that cannot be
        const Channel channel{quantity, neurons, [gains](int, uint64_t) { return std::make_unique<PidController>(gains); }};
        const uint64_t unit = out.candidates.size();
        PidCandidate c = pid_objective(run_episodes(model, suite, keys, SteerPlan{{channel}}, params.threads,
                                                    [&](size_t, const SteeredEpisode&) {
                                                        if (progress) progress->step(unit);
                                                    }),
                                       quantity);
        if (progress) progress->done(unit);
        c.gains = gains;
        out.candidates.push_back(c);
        if (c.objective > out.candidates[out.best].objective) out.best = out.candidates.size() - 1;
        if (on_candidate) on_candidate(c);
    }
    return out;
}

nlohmann::ordered_json pid_tuning_json(const PidTuning& t) {
    Json neurons = Json::array();
    for (const model::NeuronId& n : t.neurons) neurons.push_back({n.layer, n.index});
    Json candidates = Json::array();
    for (const PidCandidate& c : t.candidates) {
        Json j = gains_json(c.gains);
        j["objective"] = c.objective;
        j["success_rate"] = c.success;
        j["tracking_error"] = c.tracking_error;
        candidates.push_back(std::move(j));
    }
    const PidCandidate& best = t.candidates.at(t.best);
    return {{"schema", "interp.pid/1"},
            {"provenance", provenance_json(this_run())},
            {"gains", gains_json(best.gains)},
            {"objective", {{"value", best.objective}, {"success_rate", best.success}, {"tracking_error", best.tracking_error},
                           {"definition", "success rate - mean over episodes of min(1, mean_t |c_t - c*| / |c*|)"}}},
            {"meta", {{"concept", concept_name(t.quantity)},
                      {"neurons", neurons},
                      {"policy_fingerprint", t.policy_fingerprint},
                      {"suite", t.suite},
                      {"task", t.task},
                      {"seeds", {{"first", t.seeds.front()}, {"last", t.seeds.back()}, {"count", t.seeds.size()}}}}},
            {"search", {{"method", "random, log-uniform around the concept's error scale, K_I and K_D each 0 in a quarter of the draws; "
                                  "candidate 0 is the paper's gains"},
                        {"seed", t.params.seed},
                        {"budget", t.params.candidates},
                        {"episodes_per_candidate", t.episodes},
                        {"best", t.best},
                        {"candidates", std::move(candidates)}}}};
}

PidFile pid_read(const std::string& path) {
    const Json doc = json_read_file_ordered(path);
    const JsonFields f(doc, path, "");
    if (!f.has("schema") || !f.need("schema").is_string() || f.text("schema") != "interp.pid/1")
        fail(path, ": not a tuned PID (expected schema interp.pid/1; interp tune-pid writes one)");
    PidFile out;
    out.path = path;
    const JsonFields g = f.object("gains");
    out.gains.kp = g.number("kp", -1e9, 1e9);
    out.gains.ki = g.number("ki", -1e9, 1e9);
    out.gains.kd = g.number("kd", -1e9, 1e9);
    out.gains.window = static_cast<int>(g.integer("window", 1, 1 << 20));
    out.gains.lo = g.number("lo", -1e6, 1e6);
    out.gains.hi = g.number("hi", out.gains.lo, 1e6);
    const JsonFields m = f.object("meta");
    const std::string name = m.text("concept");
    const auto quantity = concept_from_name(name);
    if (!quantity) m.wrong("concept", "expected \"height\" or \"speed\"");
    out.quantity = *quantity;
    m.each("neurons", true, [&](const Json& j, const std::string& at) {
        if (!j.is_array() || j.size() != 2) m.wrong(at, "expected [layer, index]");
        out.neurons.push_back({m.as_integer(j[0], at + "[0]"), m.as_integer(j[1], at + "[1]")});
    });
    out.policy_fingerprint = m.text("policy_fingerprint");
    out.suite = m.text("suite");
    return out;
}

void pid_check_fit(const PidFile& pid, SteerConcept quantity, const std::vector<model::NeuronId>& neurons,
                   const std::string& policy_fingerprint, const std::string& suite) {
    if (pid.quantity != quantity) fail(pid.path, ": tuned to steer ", concept_name(pid.quantity), ", not ", concept_name(quantity));
    if (pid.neurons != neurons)
        fail(pid.path, ": tuned for another neuron set (", pid.neurons.size(), " neurons, not the ", neurons.size(),
             " given); tune one for this set with interp tune-pid");
    if (pid.policy_fingerprint != policy_fingerprint) fail(pid.path, ": tuned with another policy (fingerprint ", pid.policy_fingerprint, ")");
    if (pid.suite != suite) fail(pid.path, ": tuned on the ", pid.suite, " suite, not ", suite, "; tune one with interp tune-pid --suite ", suite);
}

}  // namespace interp::steer
