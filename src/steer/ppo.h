// PPO for a continuous action vector (Schulman et al. 2017, with CleanRL's ppo_continuous_action
// recipe and defaults, docs/DESIGN.md "Method facts"): the learning core of the RL steering controller. It
// knows nothing of the simulator: the caller builds observations, applies (clipped) actions,
// computes rewards and decides when episodes end; this module turns those into a policy.
//
//   ActorCritic          two separate tanh MLPs (actor mean, critic value) and a state-independent
//                        log-std, orthogonally initialised from a seed, parameters in one flat
//                        double buffer (the nets are tiny, and double lets the finite-difference
//                        checks run on the very code that trains)
//   ObservationNormaliser  running mean / variance of the observations (clip +-10)
//   RewardScaler         rewards divided by the running std of the discounted return (clip +-10)
//   RolloutBuffer        the steps of one rollout, filled by the caller; GAE over them
//   PpoTrainer           all of the above plus Adam, the clipped-objective update, behaviour
//                        cloning (the PID warm start), and save / load as one JSON file
//
// At the bottom, the operations with their backward passes, side by side (llm.c style), public so
// that tests/steer/ppo_test.cpp checks each against finite differences. Backward functions ADD
// (+=) into their gradient buffers, as src/policy/ops.h's do.
//
// Determinism: everything runs on the calling thread, in a fixed order, and every random draw
// (initialisation, exploration noise, minibatch shuffles) comes from the trainer's seed.
#pragma once

#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace interp::steer {

// CleanRL's ppo_continuous_action defaults; every field may be overridden.
struct PpoConfig {
    double learning_rate = 3e-4;
    bool anneal_learning_rate = true;  // lr * (1 - progress), progress the fraction of training done
    double adam_eps = 1e-5;            // PyTorch Adam, betas 0.9 / 0.999, no weight decay
    double gamma = 0.99;
    double gae_lambda = 0.95;
    int64_t steps_per_rollout = 2048;  // for the caller: when to call update()
    int64_t minibatches = 32;
    int64_t epochs = 10;
    double clip = 0.2;                 // the ratio's clip range, and the value clip's
    bool clip_value_loss = true;
    double entropy_coef = 0.0;
    double value_coef = 0.5;
    double max_grad_norm = 0.5;        // global gradient-norm ceiling; 0: none
    bool normalise_advantages = true;  // per minibatch
    double target_kl = 0;              // stop the epochs early past this approximate KL; 0: never
    int64_t hidden = 64;               // width of both hidden layers of both nets
};

// The layout of one 2-hidden-layer tanh MLP inside a flat parameter buffer: W1 [hidden, in], b1,
// W2 [hidden, hidden], b2, W3 [out, hidden], b3, from `offset` on (nn.Linear layout).
struct MlpLayout {
    int64_t in = 0, hidden = 0, out = 0;
    int64_t offset = 0;
    int64_t size() const { return hidden * in + hidden + hidden * hidden + hidden + out * hidden + out; }
};

// What an MLP's forward keeps for its backward (the input and the tanh outputs), rows at a time.
struct MlpActivations {
    int64_t rows = 0;
    std::vector<double> in, h1, h2, out;
};

class ActorCritic {
public:
    // Orthogonal weights (gain sqrt 2 for the hidden layers, 0.01 for the actor's head so that the
    // first actions are near 0 whatever the observation, 1 for the critic's), zero biases, log-std
    // 0; a pure function of the seed.
    ActorCritic(int64_t obs_dim, int64_t act_dim, int64_t hidden, uint64_t seed);

    int64_t obs_dim() const { return actor_.in; }
    int64_t act_dim() const { return actor_.out; }
    const MlpLayout& actor() const { return actor_; }
    const MlpLayout& critic() const { return critic_; }
    int64_t log_std_offset() const { return critic_.offset + critic_.size(); }

    // Every parameter: the actor, the critic, then the log-std [act_dim].
    std::vector<double>& parameters() { return params_; }
    const std::vector<double>& parameters() const { return params_; }
    std::span<const double> log_std() const { return {params_.data() + log_std_offset(), size_t(act_dim())}; }

    // On one (normalised) observation.
    std::vector<double> mean(std::span<const double> obs) const;  // the deterministic action
    double value(std::span<const double> obs) const;
    struct Sample {
        std::vector<double> action;  // mean + std * noise, unclipped: store this, clip a copy
        double log_prob = 0;
    };
    Sample sample(std::span<const double> obs, std::mt19937_64& rng) const;
    double log_prob(std::span<const double> obs, std::span<const double> action) const;

private:
    MlpLayout actor_, critic_;
    std::vector<double> params_;
};

// Running moments (Chan et al.'s parallel update, one sample at a time; CleanRL's RunningMeanStd,
// which starts at mean 0, variance 1 and a count of 1e-4).
struct RunningMoments {
    std::vector<double> mean, var;
    double count = 1e-4;
    explicit RunningMoments(int64_t dim = 0) : mean(dim, 0.0), var(dim, 1.0) {}
    void update(std::span<const double> x);
};

class ObservationNormaliser {
public:
    explicit ObservationNormaliser(int64_t dim) : moments_(dim) {}
    // clip((x - mean) / sqrt(var + 1e-8), +-10), after first folding x into the moments when
    // `update` (training); evaluation reads them frozen.
    std::vector<double> normalise(std::span<const double> x, bool update);
    std::vector<double> normalise(std::span<const double> x) const;
    RunningMoments& moments() { return moments_; }
    const RunningMoments& moments() const { return moments_; }

private:
    RunningMoments moments_;
};

class RewardScaler {
public:
    explicit RewardScaler(double gamma) : gamma_(gamma), moments_(1) {}
    // The discounted return so far is folded into the moments and the reward divided by their std
    // (clip +-10). At an episode's end (terminal or truncated) the return restarts at 0: the next
    // reward belongs to a new episode.
    double scale(double reward, bool episode_end);
    RunningMoments& moments() { return moments_; }
    const RunningMoments& moments() const { return moments_; }

private:
    double gamma_;
    double running_return_ = 0;
    RunningMoments moments_;
};

// How a step ended its episode. terminal: the task succeeded, nothing follows (no bootstrap).
// truncated: the step limit cut the episode; the future it would have had is estimated by the
// critic's value of the observation after the step.
enum class StepEnd { none, terminal, truncated };

class RolloutBuffer {
public:
    RolloutBuffer(int64_t obs_dim, int64_t act_dim) : obs_dim_(obs_dim), act_dim_(act_dim) {}

    // One step: the normalised observation the action was drawn from, the unclipped action, its
    // log-prob and the critic's value there, the (scaled) reward, how the step ended, and
    // next_value = V(the observation after the step). next_value is read after a truncated step
    // and after the buffer's last step when it ends mid-episode; pass it always, or 0 otherwise.
    void add(std::span<const double> obs, std::span<const double> action, double log_prob, double value, double reward,
             StepEnd end, double next_value);
    int64_t size() const { return int64_t(rewards_.size()); }
    void clear();

    // GAE(gamma, lambda) over the stored steps, episodes cut at terminal and truncated steps;
    // returns = advantages + values.
    void compute_advantages(double gamma, double lambda);

    int64_t obs_dim() const { return obs_dim_; }
    int64_t act_dim() const { return act_dim_; }
    const std::vector<double>& observations() const { return obs_; }  // [size, obs_dim]
    const std::vector<double>& actions() const { return actions_; }   // [size, act_dim]
    const std::vector<double>& log_probs() const { return log_probs_; }
    const std::vector<double>& values() const { return values_; }
    const std::vector<double>& rewards() const { return rewards_; }
    const std::vector<double>& advantages() const { return advantages_; }
    const std::vector<double>& returns() const { return returns_; }

private:
    int64_t obs_dim_, act_dim_;
    std::vector<double> obs_, actions_, log_probs_, values_, rewards_, next_values_, advantages_, returns_;
    std::vector<StepEnd> ends_;
};

// One minibatch as the loss reads it (row-major, `rows` rows).
struct PpoBatch {
    int64_t rows = 0;
    std::vector<double> obs, actions, old_log_probs, advantages, returns, old_values;
};

struct PpoLoss {
    double total = 0;  // policy - entropy_coef * entropy + value_coef * value
    double policy = 0, value = 0, entropy = 0;
    double approx_kl = 0;      // mean((ratio - 1) - log ratio), Schulman's low-variance estimator
    double clip_fraction = 0;  // share of rows with |ratio - 1| > clip
};

// The PPO loss of a minibatch (advantages normalised inside when the config says so) and, when
// `grad` is given (the parameters' size), its gradient added into it.
PpoLoss ppo_loss(const ActorCritic& net, const PpoBatch& batch, const PpoConfig& config, std::vector<double>* grad);

// Adam's moments, kept from one update to the next as one optimiser is in CleanRL.
struct AdamState {
    std::vector<double> m, v;
    int64_t steps = 0;
};

// One update's record; losses, KL and clip fraction are means over its minibatches.
struct PpoStats {
    double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
    double explained_variance = 0;  // of the returns by the rollout's values; NaN when the returns are constant
    double learning_rate = 0;
    double grad_norm = 0;  // mean, before clipping
    int64_t minibatches = 0;
};

class PpoTrainer {
public:
    PpoTrainer(int64_t obs_dim, int64_t act_dim, const PpoConfig& config, uint64_t seed);

    const PpoConfig& config() const { return config_; }
    ActorCritic& policy() { return net_; }
    const ActorCritic& policy() const { return net_; }
    ObservationNormaliser& observations() { return obs_norm_; }
    const ObservationNormaliser& observations() const { return obs_norm_; }
    RewardScaler& rewards() { return reward_scale_; }
    std::mt19937_64& rng() { return rng_; }

    // A training step's choice from a raw observation: folds it into the normaliser, samples.
    struct Choice {
        std::vector<double> obs;     // normalised: what the buffer stores
        std::vector<double> action;  // unclipped
        double log_prob = 0, value = 0;
    };
    Choice explore(std::span<const double> raw_obs);
    // Evaluation: the mean action, the normaliser frozen.
    std::vector<double> act(std::span<const double> raw_obs) const;
    // V(raw observation), the normaliser frozen: a RolloutBuffer::add next_value.
    double value(std::span<const double> raw_obs) const;

    // Advantages of `buffer`, then `epochs` passes of shuffled minibatches with Adam; progress in
    // [0, 1) anneals the learning rate (CleanRL: (iteration - 1) / iterations).
    PpoStats update(RolloutBuffer& buffer, double progress);

    // Behaviour cloning: fits the actor's mean to `targets` [rows, act_dim] by mean squared error
    // on the raw `observations` [rows, obs_dim] (folded into the normaliser first, by every call,
    // so that PPO starts from the statistics the clone was fitted on), and, when `returns` [rows] is not
    // empty, the critic to them (in the scaled reward's units). Shuffled minibatches of 64, a
    // fresh Adam at `lr`, the config's gradient clip; the log-std is left as it is. Returns the
    // actor's final MSE over all rows.
    double imitate(std::span<const double> observations, std::span<const double> targets, int64_t epochs, double lr,
                   std::span<const double> returns = {});

    // The controller as one JSON file ("interp.rl/1": dimensions, every parameter by name, the
    // normaliser and reward-scale moments, and `meta`, the caller's free-form object), written
    // atomically. Adam's moments are not kept: a loaded trainer acts, or trains afresh.
    void save(const std::string& path, const nlohmann::json& meta) const;
    std::string file_text(const nlohmann::json& meta, const std::string& path) const;  // the bytes save writes
    struct Loaded;
    // Throws Error "path: <field>: what is wrong" for a file that is not such a controller.
    static Loaded load(const std::string& path, const PpoConfig& config = {}, uint64_t seed = 0);
    // The same from the file's JSON, read already (from another rank); `path` names it in errors.
    static Loaded from_json(const nlohmann::json& file, const std::string& path, const PpoConfig& config = {}, uint64_t seed = 0);

private:
    PpoConfig config_;
    ActorCritic net_;
    ObservationNormaliser obs_norm_;
    RewardScaler reward_scale_;
    std::mt19937_64 rng_;
    AdamState adam_;
};

struct PpoTrainer::Loaded {
    PpoTrainer trainer;
    nlohmann::json meta;
};

// ---- operations, forward and backward side by side ----

// out = tanh(x); backward from the output: dx += dout * (1 - out^2).
void tanh_forward(double* out, const double* x, int64_t n);
void tanh_backward(double* dx, const double* dout, const double* out, int64_t n);

// out = W3 tanh(W2 tanh(W1 x + b1) + b2) + b3 on rows of x; backward adds into dparams (at the
// layout's offsets in a buffer the parameters' size) and into dx unless it is null.
void mlp_forward(const double* params, const MlpLayout& layout, const double* x, int64_t rows, MlpActivations& act);
void mlp_backward(double* dparams, double* dx, const double* dout, const double* params, const MlpLayout& layout,
                  const MlpActivations& act);

// log N(action; mean, exp(log_std)^2), summed over a row's act_dim dimensions.
void gaussian_log_prob_forward(double* log_prob, const double* action, const double* mean, const double* log_std,
                               int64_t rows, int64_t act_dim);
void gaussian_log_prob_backward(double* dmean, double* dlog_std, const double* dlog_prob, const double* action,
                                const double* mean, const double* log_std, int64_t rows, int64_t act_dim);

// The clipped surrogate, mean over rows of max(-A ratio, -A clip(ratio, 1 - clip, 1 + clip)),
// ratio = exp(log_prob - old_log_prob); its gradient w.r.t. log_prob (times dloss).
double clipped_surrogate_forward(const double* log_prob, const double* old_log_prob, const double* advantage,
                                 int64_t rows, double clip);
void clipped_surrogate_backward(double* dlog_prob, const double* log_prob, const double* old_log_prob,
                                const double* advantage, int64_t rows, double clip, double dloss);

// 0.5 * mean over rows of max((v - R)^2, (v_old + clip(v - v_old, +-clip) - R)^2), or of
// (v - R)^2 alone when clip is 0; its gradient w.r.t. v (times dloss).
double value_loss_forward(const double* value, const double* old_value, const double* returns, int64_t rows,
                          double clip);
void value_loss_backward(double* dvalue, const double* value, const double* old_value, const double* returns,
                         int64_t rows, double clip, double dloss);

}  // namespace interp::steer
