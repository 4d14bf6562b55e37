#include "src/steer/rl.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/json-fields.h"
#include "src/core/json-file.h"
#include "src/core/stats.h"
#include "src/dist/cluster.h"
#include "src/dist/wire.h"

namespace interp::steer {

double alpha_from_action(double u) { return 0.5 * kRlAlphaMax * (1.0 + std::clamp(u, -1.0, 1.0)); }
double action_from_alpha(double alpha) { return alpha / (0.5 * kRlAlphaMax) - 1.0; }

namespace {

// One step of a training episode, as the rollout buffer and the warm start read it.
struct RlStep {
    std::vector<double> raw, obs, action;  // the state as observed and normalised; u, unclipped
    double log_prob = 0, value = 0, reward = 0;
};

struct RlEpisodeLog {
    std::vector<RlStep> steps;
    bool success = false;
    double next_value = 0;  // V of the state after the last step (the bootstrap of a truncated episode)
};

enum class RlMode { act, explore, imitate };

// [a_t, a_t - a_{t-1}, alpha_{t-1}, t/T]
std::vector<double> rl_state(const ControlInput& in, const std::vector<float>& previous_activations,
                             const std::vector<float>& previous_alpha) {
    const size_t k = in.activations.size();
    std::vector<double> s(3 * k + 1, 0.0);
    for (size_t i = 0; i < k; ++i) {
        s[i] = in.activations[i];
        if (previous_activations.size() == k) s[k + i] = in.activations[i] - previous_activations[i];
        if (previous_alpha.size() == k) s[2 * k + i] = previous_alpha[i];
    }
    s[3 * k] = static_cast<double>(in.step) / std::max(1, in.horizon);
    return s;
}

// The controller in its three uses: acting with the mean (evaluation), exploring (PPO's
// rollouts, logged), or following a teacher (the PID warm start, logged).
class RlController final : public Controller {
public:
    RlController(const PpoTrainer& trainer, RlMode mode, double lambda, uint64_t noise_seed, RlEpisodeLog* log,
                 std::unique_ptr<Controller> teacher = {})
        : trainer_(trainer), mode_(mode), lambda_(lambda), rng_(noise_seed), log_(log), teacher_(std::move(teacher)) {}

    void reset() override {
        previous_activations_.clear();
        previous_alpha_.clear();
        if (teacher_) teacher_->reset();
        if (log_) *log_ = {};
    }

    bool control(const ControlInput& in, std::span<float> alpha) override {
        if (log_ && !log_->steps.empty()) log_->steps.back().reward = in.value;  // r_steer of the last action
        RlStep step;
        step.raw = rl_state(in, previous_activations_, previous_alpha_);
        if (mode_ == RlMode::imitate) {
            teacher_->control(in, alpha);
            for (float a : alpha) step.action.push_back(action_from_alpha(a));
        } else if (mode_ == RlMode::act) {
            step.action = trainer_.act(step.raw);
        } else {
            step.obs = trainer_.observations().normalise(step.raw);
            ActorCritic::Sample sample = trainer_.policy().sample(step.obs, rng_);
            step.action = std::move(sample.action);
            step.log_prob = sample.log_prob;
            step.value = trainer_.policy().value(step.obs);
        }
        if (mode_ != RlMode::imitate)
            for (size_t i = 0; i < alpha.size(); ++i) alpha[i] = static_cast<float>(alpha_from_action(step.action[i]));
        previous_activations_.assign(in.activations.begin(), in.activations.end());
        previous_alpha_.assign(alpha.begin(), alpha.end());
        if (log_) log_->steps.push_back(std::move(step));
        return true;
    }

    void finish(const ControlInput& last, bool success) override {
        if (!log_ || log_->steps.empty()) return;
        log_->steps.back().reward = last.value + (success ? lambda_ : 0.0);
        log_->success = success;
        log_->next_value = trainer_.value(rl_state(last, previous_activations_, previous_alpha_));
    }

private:
    const PpoTrainer& trainer_;
    RlMode mode_;
    double lambda_;
    std::mt19937_64 rng_;
    RlEpisodeLog* log_;
    std::unique_ptr<Controller> teacher_;
    std::vector<float> previous_activations_, previous_alpha_;
};

// An episode's noise stream: splitmix64 of the training seed and the episode's seed.
uint64_t noise_seed(uint64_t seed, uint64_t episode_seed) {
    uint64_t z = seed * 0x9e3779b97f4a7c15ull + episode_seed + 0x632be59bd9b4e019ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

RlIteration iteration_record(int iteration, const std::vector<SteeredEpisode>& episodes, const std::vector<RlEpisodeLog>& logs,
                             SteerConcept quantity) {
    RlIteration it;
    it.iteration = iteration;
    it.episodes = static_cast<int>(episodes.size());
    double alpha_sum = 0;
    int64_t alpha_count = 0;
    for (size_t j = 0; j < episodes.size(); ++j) {
        const SteeredEpisode& e = episodes[j];
        double ret = 0;
        for (const RlStep& s : logs[j].steps) ret += s.reward;
        it.return_mean += ret / episodes.size();
        it.success_rate += (e.success ? 1.0 : 0.0) / episodes.size();
        const std::vector<double>& trace = quantity == SteerConcept::height ? e.height_m : e.speed_cm_s;
        it.metric_mean += mean_of(trace) / episodes.size();
        it.steps += e.execution_steps();
        for (float a : e.channels[0].alpha) alpha_sum += a, ++alpha_count;
    }
    it.alpha_mean = alpha_count ? alpha_sum / alpha_count : 0.0;
    return it;
}

}  // namespace

nlohmann::json RlMeta::json() const {
    nlohmann::json set = nlohmann::json::array();
    for (const model::NeuronId& n : neurons) set.push_back({n.layer, n.index});
    return {{"concept", concept_name(quantity)}, {"neurons", set}, {"policy_fingerprint", policy_fingerprint},
            {"suite", suite}, {"task", task}, {"lambda", lambda}, {"pid_init", pid_init}, {"seed", seed},
            {"iterations", iterations}};
}

RlMeta RlMeta::from_json(const nlohmann::json& meta, const std::string& path) {
    const std::string where = path + ": meta";
    RlMeta m;
    const std::string name = json_get_string(meta, "concept", where);
    const std::optional<SteerConcept> quantity = concept_from_name(name);
    if (!quantity) fail(where, ": 'concept' is '", name, "', expected height or speed");
    m.quantity = *quantity;
    if (!meta.contains("neurons") || !meta["neurons"].is_array()) fail(where, ": 'neurons' must be a list of [layer, index]");
    for (const auto& n : meta["neurons"]) {
        if (!n.is_array() || n.size() != 2 || !n[0].is_number_integer() || !n[1].is_number_integer())
            fail(where, ": 'neurons' must be a list of [layer, index]");
        m.neurons.push_back({n[0].get<int64_t>(), n[1].get<int64_t>()});
    }
    m.policy_fingerprint = json_get_string(meta, "policy_fingerprint", where);
    m.suite = json_get_string(meta, "suite", where);
    m.task = json_get_string(meta, "task", where);
    m.lambda = json_get_number(meta, "lambda", where, 0, 1e6);
    m.pid_init = json_get_bool(meta, "pid_init", where);
    m.seed = static_cast<uint64_t>(json_get_int(meta, "seed", where));
    m.iterations = static_cast<int>(json_get_int(meta, "iterations", where));
    return m;
}

RlPolicy rl_load(const std::string& path) { return rl_parse(read_text_file(path), path); }

RlPolicy rl_parse(const std::string& text, const std::string& path) {
    PpoTrainer::Loaded loaded = PpoTrainer::from_json(json_parse(text, path), path);
    RlPolicy rl;
    rl.meta = RlMeta::from_json(loaded.meta, path);
    const int64_t k = static_cast<int64_t>(rl.meta.neurons.size());
    if (loaded.trainer.policy().obs_dim() != 3 * k + 1 || loaded.trainer.policy().act_dim() != k)
        fail(path, ": the networks' shape (", loaded.trainer.policy().obs_dim(), " inputs, ", loaded.trainer.policy().act_dim(),
             " outputs) does not fit its set of ", k, " neurons");
    rl.trainer = std::make_shared<const PpoTrainer>(std::move(loaded.trainer));
    rl.path = path;
    return rl;
}

void rl_check_fit(const RlPolicy& rl, SteerConcept quantity, const std::vector<model::NeuronId>& neurons,
                  const std::string& policy_fingerprint) {
    if (rl.meta.quantity != quantity)
        fail(rl.path, ": trained to steer ", concept_name(rl.meta.quantity), ", not ", concept_name(quantity));
    if (rl.meta.neurons != neurons)
        fail(rl.path, ": trained on another neuron set (", rl.meta.neurons.size(), " neurons, not the ", neurons.size(),
             " given); train one for this set with interp train-rl");
    if (rl.meta.policy_fingerprint != policy_fingerprint)
        fail(rl.path, ": trained with another policy (fingerprint ", rl.meta.policy_fingerprint, ")");
}

ControllerMaker rl_controller_maker(const RlPolicy& rl) {
    return [trainer = rl.trainer, lambda = rl.meta.lambda](int, uint64_t) {
        return std::make_unique<RlController>(*trainer, RlMode::act, lambda, 0, nullptr);
    };
}

RlTraining train_rl(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<int>& tasks, SteerConcept quantity,
                    const std::vector<model::NeuronId>& neurons, const RlTrainParams& params,
                    const std::function<void(const RlIteration&)>& on_iteration) {
    if (tasks.empty() || neurons.empty()) fail("train-rl: no task or no neuron to train for");
    const int64_t k = static_cast<int64_t>(neurons.size());
    RlTraining out;
    out.trainer = std::make_shared<PpoTrainer>(3 * k + 1, k, params.ppo, params.seed);
    PpoTrainer& trainer = *out.trainer;
    uint64_t next_seed = kFirstTrainingSeed;

    // A batch of episodes (tasks in turn, fresh training seeds), logged in order.
    auto batch = [&](RlMode mode, int n, std::vector<RlEpisodeLog>& logs) {
        std::vector<EpisodeKey> keys;
        for (int j = 0; j < n; ++j) keys.emplace_back(tasks[j % tasks.size()], next_seed++);
        logs.assign(n, {});
        const uint64_t first = keys.front().second;
        Channel channel{quantity, neurons, [&](int, uint64_t seed) -> std::unique_ptr<Controller> {
                            RlEpisodeLog* log = &logs[seed - first];
                            std::unique_ptr<Controller> teacher;
                            if (mode == RlMode::imitate) teacher = std::make_unique<PidController>(params.pid);
                            return std::make_unique<RlController>(trainer, mode, params.lambda, noise_seed(params.seed, seed), log,
                                                                  std::move(teacher));
                        }};
        return run_episodes(model, suite, keys, SteerPlan{{channel}}, params.threads);
    };

    if (params.pid_init) {
        std::vector<RlEpisodeLog> logs;
        const std::vector<SteeredEpisode> episodes = batch(RlMode::imitate, params.imitation_episodes, logs);
        std::vector<double> states, targets, returns;
        for (const RlEpisodeLog& log : logs) {
            std::vector<double> scaled;
            for (size_t t = 0; t < log.steps.size(); ++t)
                scaled.push_back(trainer.rewards().scale(log.steps[t].reward, t + 1 == log.steps.size()));
            std::vector<double> ret(scaled.size());
            for (size_t t = scaled.size(); t-- > 0;) ret[t] = scaled[t] + (t + 1 < scaled.size() ? params.ppo.gamma * ret[t + 1] : 0.0);
            for (size_t t = 0; t < log.steps.size(); ++t) {
                states.insert(states.end(), log.steps[t].raw.begin(), log.steps[t].raw.end());
                targets.insert(targets.end(), log.steps[t].action.begin(), log.steps[t].action.end());
            }
            returns.insert(returns.end(), ret.begin(), ret.end());
        }
        RlIteration it = iteration_record(0, episodes, logs, quantity);
        if (!returns.empty()) it.imitation_mse = trainer.imitate(states, targets, params.imitation_epochs, params.imitation_lr, returns);
        out.curve.push_back(it);
        if (on_iteration) on_iteration(it);
    }

    for (int i = 1; i <= params.iterations; ++i) {
        std::vector<RlEpisodeLog> logs;
        const std::vector<SteeredEpisode> episodes = batch(RlMode::explore, params.episodes_per_iteration, logs);
        RolloutBuffer buffer(3 * k + 1, k);
        for (const RlEpisodeLog& log : logs)
            for (size_t t = 0; t < log.steps.size(); ++t) {
                const RlStep& s = log.steps[t];
                trainer.observations().moments().update(s.raw);
                const bool last = t + 1 == log.steps.size();
                const StepEnd end = !last ? StepEnd::none : log.success ? StepEnd::terminal : StepEnd::truncated;
                buffer.add(s.obs, s.action, s.log_prob, s.value, trainer.rewards().scale(s.reward, last), end,
                           end == StepEnd::truncated ? log.next_value : 0.0);
            }
        RlIteration it = iteration_record(i, episodes, logs, quantity);
        if (buffer.size() > 0) it.stats = trainer.update(buffer, static_cast<double>(i - 1) / params.iterations);
        out.curve.push_back(it);
        if (on_iteration) on_iteration(it);
    }
    return out;
}

nlohmann::ordered_json rl_curve_json(const std::vector<RlIteration>& curve, const RlMeta& meta) {
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (const RlIteration& it : curve)
        rows.push_back({{"iteration", it.iteration},
                        {"episodes", it.episodes},
                        {"steps", it.steps},
                        {"return_mean", it.return_mean},
                        {"success_rate", it.success_rate},
                        {"metric_mean", it.metric_mean},
                        {"alpha_mean", it.alpha_mean},
                        {"policy_loss", it.stats.policy_loss},
                        {"value_loss", it.stats.value_loss},
                        {"entropy", it.stats.entropy},
                        {"approx_kl", it.stats.approx_kl},
                        {"clip_fraction", it.stats.clip_fraction},
                        {"explained_variance", std::isfinite(it.stats.explained_variance) ? nlohmann::ordered_json(it.stats.explained_variance)
                                                                                           : nlohmann::ordered_json(nullptr)},
                        {"imitation_mse", it.imitation_mse}});
    return {{"schema", "interp.rl_curve/1"}, {"provenance", provenance_json(this_run())}, {"meta", nlohmann::ordered_json::parse(meta.json().dump())}, {"iterations", rows}};
}

RlCurve rl_curve_read(const std::string& path) {
    const nlohmann::ordered_json doc = json_read_file_ordered(path);
    const JsonFields f(doc, path, "");
    if (!f.has("schema") || !f.need("schema").is_string() || f.text("schema") != "interp.rl_curve/1")
        fail(path, ": not a learning curve (expected schema interp.rl_curve/1; interp train-rl writes one beside its controller)");
    RlCurve out;
    out.path = path;
    out.provenance = provenance_of(doc);
    out.meta = RlMeta::from_json(nlohmann::json::parse(f.need("meta").dump()), path);
    f.each("iterations", true, [&](const nlohmann::ordered_json& j, const std::string& at) {
        const JsonFields row(j, path, at);
        RlIteration it;
        it.iteration = static_cast<int>(row.integer("iteration", 0, 1 << 24));
        it.episodes = static_cast<int>(row.integer("episodes", 0, 1 << 24));
        it.return_mean = row.number("return_mean", -kAnyFinite, kAnyFinite);
        it.success_rate = row.number("success_rate", 0, 1);
        it.metric_mean = row.number("metric_mean", -kAnyFinite, kAnyFinite);
        it.alpha_mean = row.number("alpha_mean", -kAnyFinite, kAnyFinite);
        out.iterations.push_back(it);
    });
    if (out.iterations.empty()) f.wrong("iterations", "expected a non-empty list");
    return out;
}

std::string rl_curve_path(const std::string& path) {
    const std::filesystem::path p(path);
    return (p.parent_path() / (p.stem().string() + ".curve.json")).string();
}

namespace {

// A trained controller's two files as text: the controller (meta completed from params) and its
// learning curve.
std::pair<std::string, std::string> trained_files(const vla::PolicyModel& model, const sim::Suite& suite, const RlJob& job,
                                                  const RlTrainParams& params,
                                                  const std::function<void(const RlIteration&)>& on_iteration) {
    const RlTraining training = train_rl(model, suite, job.tasks, job.meta.quantity, job.meta.neurons, params, on_iteration);
    RlMeta meta = job.meta;
    meta.iterations = params.iterations;
    meta.seed = params.seed;
    meta.lambda = params.lambda;
    meta.pid_init = params.pid_init;
    return {training.trainer->file_text(meta.json(), job.path), json_file_text(rl_curve_json(training.curve, meta))};
}

void write_trained(const RlJob& job, const std::pair<std::string, std::string>& files) {
    write_file_atomic(job.path, files.first);
    write_file_atomic(rl_curve_path(job.path), files.second);
}

}  // namespace

RlPolicy train_rl_file(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<int>& tasks, RlMeta meta,
                       const RlTrainParams& params, const std::string& path, const std::function<void(const RlIteration&)>& on_iteration) {
    const RlJob job{tasks, std::move(meta), path};
    const auto files = trained_files(model, suite, job, params, on_iteration);
    write_trained(job, files);
    return rl_parse(files.first, path);
}

uint64_t rl_job_episodes(const RlTrainParams& params) {
    const int64_t warm = params.pid_init ? params.imitation_episodes : 0;
    return static_cast<uint64_t>(std::max<int64_t>(0, warm + int64_t{params.iterations} * params.episodes_per_iteration));
}

std::vector<RlPolicy> train_rl_jobs(const vla::PolicyModel& model, const sim::Suite& suite, const std::vector<RlJob>& jobs,
                                    const RlTrainParams& params, UnitProgress* progress) {
    std::vector<std::string> texts(jobs.size());  // rank 0: each controller as written
    dist::gather(
        std::vector<double>(jobs.size(), 1.0),  // every job has the same budget of episodes
        [&](int64_t begin, int64_t end, const dist::Emit& emit) {
            for (int64_t j = begin; j < end; ++j) {
                const auto [controller, curve] = trained_files(model, suite, jobs[j], params, [&, j](const RlIteration& it) {
                    if (progress) progress->step(static_cast<uint64_t>(j), static_cast<uint64_t>(it.episodes));
                });
                dist::Packer out;
                out.put(controller).put(curve);
                emit(j, out.take());
            }
        },
        [&](int64_t j, std::string&& bytes) {
            std::pair<std::string, std::string> files;
            dist::Unpacker in(bytes);
            in.get(files.first), in.get(files.second);
            write_trained(jobs[j], files);
            texts[j] = std::move(files.first);
            if (progress) progress->done(static_cast<uint64_t>(j));
        });
    std::vector<RlPolicy> controllers;
    for (size_t j = 0; j < jobs.size(); ++j) controllers.push_back(rl_parse(dist::broadcast(texts[j]), jobs[j].path));
    return controllers;
}

}  // namespace interp::steer
