#include "src/steer/ppo.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>
#include <utility>

#include <Eigen/Dense>

#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/policy/ops.h"

namespace interp::steer {

namespace {

constexpr double kHalfLog2Pi = 0.91893853320467274178;  // 0.5 * log(2 pi)
constexpr double kNormEps = 1e-8;                        // inside the normalisers' square roots
constexpr double kNormClip = 10;                         // both normalisers clip to +-10
constexpr int64_t kImitationBatch = 64;
constexpr const char* kSchema = "interp.rl/1";

// The six tensors of an MLP, in buffer order.
struct MlpOffsets {
    int64_t w1, b1, w2, b2, w3, b3;
    explicit MlpOffsets(const MlpLayout& l)
        : w1(l.offset), b1(w1 + l.hidden * l.in), w2(b1 + l.hidden), b2(w2 + l.hidden * l.hidden), w3(b2 + l.hidden),
          b3(w3 + l.out * l.hidden) {}
};

// torch.nn.init.orthogonal_: the Q of a Gaussian matrix's QR (of its transpose when it is wide),
// columns signed so that R's diagonal is positive, times `gain`; written row-major into w.
void orthogonal_init(double* w, int64_t rows, int64_t cols, double gain, std::mt19937_64& rng) {
    std::normal_distribution<double> normal(0.0, 1.0);
    const bool wide = rows < cols;
    const int64_t m = wide ? cols : rows, n = wide ? rows : cols;
    Eigen::MatrixXd a(m, n);
    for (int64_t i = 0; i < m; ++i)
        for (int64_t j = 0; j < n; ++j) a(i, j) = normal(rng);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(m, n);
    for (int64_t j = 0; j < n; ++j)
        if (qr.matrixQR()(j, j) < 0) q.col(j) *= -1;
    for (int64_t r = 0; r < rows; ++r)
        for (int64_t c = 0; c < cols; ++c) w[r * cols + c] = gain * (wide ? q(c, r) : q(r, c));
}

void mlp_init(double* params, const MlpLayout& l, double head_gain, std::mt19937_64& rng) {
    const MlpOffsets o(l);
    std::fill(params + l.offset, params + l.offset + l.size(), 0.0);
    orthogonal_init(params + o.w1, l.hidden, l.in, std::sqrt(2.0), rng);
    orthogonal_init(params + o.w2, l.hidden, l.hidden, std::sqrt(2.0), rng);
    orthogonal_init(params + o.w3, l.out, l.hidden, head_gain, rng);
}

double clip_norm(double x) { return std::clamp(x, -kNormClip, kNormClip); }

void check_width(std::span<const double> x, int64_t expected, const char* what) {
    if (int64_t(x.size()) != expected) fail("PPO: ", what, " of ", x.size(), " values where ", expected, " belong");
}

// One step of PyTorch's Adam (betas 0.9 / 0.999, bias-corrected, no weight decay).
void adam_step(AdamState& s, std::vector<double>& params, const std::vector<double>& grads, double lr, double eps) {
    constexpr double b1 = 0.9, b2 = 0.999;
    if (s.m.empty()) s.m.assign(params.size(), 0.0), s.v.assign(params.size(), 0.0);
    ++s.steps;
    const double c1 = 1 - std::pow(b1, double(s.steps)), c2 = 1 - std::pow(b2, double(s.steps));
    for (size_t i = 0; i < params.size(); ++i) {
        s.m[i] = b1 * s.m[i] + (1 - b1) * grads[i];
        s.v[i] = b2 * s.v[i] + (1 - b2) * grads[i] * grads[i];
        params[i] -= lr * (s.m[i] / c1) / (std::sqrt(s.v[i] / c2) + eps);
    }
}

// Scales g to norm at most max_norm (0: no ceiling); returns the norm before.
double clip_gradient_norm(std::vector<double>& g, double max_norm) {
    double s = 0;
    for (double x : g) s += x * x;
    const double norm = std::sqrt(s);
    if (max_norm > 0 && norm > max_norm)
        for (double& x : g) x *= max_norm / (norm + 1e-6);  // PyTorch's clip_grad_norm_ adds 1e-6
    return norm;
}

// 0, 1, ..., n - 1 in an order drawn from rng (Fisher-Yates).
std::vector<int64_t> shuffled(int64_t n, std::mt19937_64& rng) {
    std::vector<int64_t> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    std::shuffle(idx.begin(), idx.end(), rng);
    return idx;
}

void gather_rows(std::vector<double>& out, const std::vector<double>& from, std::span<const int64_t> rows,
                 int64_t width) {
    out.resize(rows.size() * width);
    for (size_t r = 0; r < rows.size(); ++r)
        std::copy_n(from.begin() + rows[r] * width, width, out.begin() + r * width);
}

double explained_variance(const std::vector<double>& predicted, const std::vector<double>& truth) {
    const double n = double(truth.size());
    double mean_y = 0, mean_d = 0;
    for (size_t i = 0; i < truth.size(); ++i) mean_y += truth[i], mean_d += truth[i] - predicted[i];
    mean_y /= n, mean_d /= n;
    double var_y = 0, var_d = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
        var_y += (truth[i] - mean_y) * (truth[i] - mean_y);
        const double d = truth[i] - predicted[i] - mean_d;
        var_d += d * d;
    }
    return var_y == 0 ? std::nan("") : 1 - var_d / var_y;
}


// mean over n entries of (out - target)^2; its gradient added into dout unless null.
double mean_squared_error(const double* out, const double* target, int64_t n, double* dout) {
    double s = 0;
    for (int64_t i = 0; i < n; ++i) {
        const double d = out[i] - target[i];
        s += d * d;
        if (dout) dout[i] += 2 * d / double(n);
    }
    return s / double(n);
}

// The parameter tensors as a file names them (PyTorch's names for CleanRL's Agent).
struct NamedTensor {
    std::string name;
    int64_t offset, numel;
};

// The actor's and the critic's layouts, one after the other from offset 0.
std::pair<MlpLayout, MlpLayout> actor_critic_layouts(int64_t obs_dim, int64_t act_dim, int64_t hidden) {
    const MlpLayout actor{obs_dim, hidden, act_dim, 0};
    return {actor, MlpLayout{obs_dim, hidden, 1, actor.size()}};
}

// In buffer order, contiguous from 0: the actor, the critic, the log-std.
std::vector<NamedTensor> named_tensors(const MlpLayout& actor, const MlpLayout& critic) {
    std::vector<NamedTensor> t;
    for (const auto& [prefix, l] : {std::pair{"actor_mean", actor}, std::pair{"critic", critic}}) {
        const MlpOffsets o(l);
        const std::string p = prefix;
        t.push_back({p + ".0.weight", o.w1, l.hidden * l.in});
        t.push_back({p + ".0.bias", o.b1, l.hidden});
        t.push_back({p + ".2.weight", o.w2, l.hidden * l.hidden});
        t.push_back({p + ".2.bias", o.b2, l.hidden});
        t.push_back({p + ".4.weight", o.w3, l.out * l.hidden});
        t.push_back({p + ".4.bias", o.b3, l.out});
    }
    t.push_back({"actor_logstd", critic.offset + critic.size(), actor.out});
    return t;
}

nlohmann::ordered_json moments_json(const RunningMoments& m) {
    return {{"mean", m.mean}, {"var", m.var}, {"count", m.count}};
}

// obj[key] as exactly n finite numbers, appended to out (only once the file has shown that it
// holds them, so that a forged size cannot make it allocate); errors name `where` and the key.
void read_numbers(const nlohmann::json& obj, const std::string& key, int64_t n, const std::string& where,
                  std::vector<double>& out) {
    if (!obj.is_object()) fail(where, ": not a JSON object");
    const auto it = obj.find(key);
    if (it == obj.end()) fail(where, ": '", key, "' is missing");
    if (!it->is_array() || int64_t(it->size()) != n)
        fail(where, ": '", key, "' must be an array of ", n, " numbers, not ",
             it->is_array() ? cat(it->size(), " entries") : std::string(it->type_name()));
    for (int64_t i = 0; i < n; ++i) {
        const auto& v = (*it)[size_t(i)];
        if (!v.is_number() || !std::isfinite(v.get<double>()))
            fail(where, ": '", key, "' entry ", i, " must be a finite number, not ", v.dump());
        out.push_back(v.get<double>());
    }
}

void read_moments(const nlohmann::json& file, const std::string& key, RunningMoments& m, const std::string& path) {
    const auto it = file.find(key);
    if (it == file.end()) fail(path, ": '", key, "' is missing");
    const std::string where = cat(path, ": ", key);
    const int64_t n = int64_t(m.mean.size());
    m.mean.clear(), m.var.clear();
    read_numbers(*it, "mean", n, where, m.mean);
    read_numbers(*it, "var", n, where, m.var);
    m.count = json_get_number(*it, "count", where);
    if (!(m.count > 0) || !std::isfinite(m.count)) fail(where, ": 'count' must be positive, not ", m.count);
    for (double v : m.var)
        if (v < 0) fail(where, ": 'var' holds a negative variance, ", v);
}

int64_t read_size(const nlohmann::json& file, const std::string& key, const std::string& path) {
    const int64_t n = json_get_int(file, key, path);
    if (n < 1 || n > (1 << 16)) fail(path, ": '", key, "' must lie in [1, 65536], not ", n);
    return n;
}

}  // namespace

// ---- operations ----

void tanh_forward(double* out, const double* x, int64_t n) {
    for (int64_t i = 0; i < n; ++i) out[i] = std::tanh(x[i]);
}

void tanh_backward(double* dx, const double* dout, const double* out, int64_t n) {
    for (int64_t i = 0; i < n; ++i) dx[i] += dout[i] * (1 - out[i] * out[i]);
}

void mlp_forward(const double* params, const MlpLayout& l, const double* x, int64_t rows, MlpActivations& a) {
    const MlpOffsets o(l);
    a.rows = rows;
    a.in.assign(x, x + rows * l.in);
    a.h1.resize(rows * l.hidden);
    a.h2.resize(rows * l.hidden);
    a.out.resize(rows * l.out);
    policy::linear_forward<double>(a.h1.data(), x, params + o.w1, params + o.b1, rows, l.in, l.hidden);
    tanh_forward(a.h1.data(), a.h1.data(), rows * l.hidden);
    policy::linear_forward<double>(a.h2.data(), a.h1.data(), params + o.w2, params + o.b2, rows, l.hidden, l.hidden);
    tanh_forward(a.h2.data(), a.h2.data(), rows * l.hidden);
    policy::linear_forward<double>(a.out.data(), a.h2.data(), params + o.w3, params + o.b3, rows, l.hidden, l.out);
}

void mlp_backward(double* dparams, double* dx, const double* dout, const double* params, const MlpLayout& l,
                  const MlpActivations& a) {
    const MlpOffsets o(l);
    const int64_t n = a.rows * l.hidden;
    std::vector<double> dh2(n, 0.0), dz2(n, 0.0), dh1(n, 0.0), dz1(n, 0.0);
    policy::linear_backward<double>(dh2.data(), dparams + o.w3, dparams + o.b3, dout, a.h2.data(), params + o.w3,
                                    a.rows, l.hidden, l.out);
    tanh_backward(dz2.data(), dh2.data(), a.h2.data(), n);
    policy::linear_backward<double>(dh1.data(), dparams + o.w2, dparams + o.b2, dz2.data(), a.h1.data(), params + o.w2,
                                    a.rows, l.hidden, l.hidden);
    tanh_backward(dz1.data(), dh1.data(), a.h1.data(), n);
    policy::linear_backward<double>(dx, dparams + o.w1, dparams + o.b1, dz1.data(), a.in.data(), params + o.w1, a.rows,
                                    l.in, l.hidden);
}

void gaussian_log_prob_forward(double* log_prob, const double* action, const double* mean, const double* log_std,
                               int64_t rows, int64_t act_dim) {
    for (int64_t r = 0; r < rows; ++r) {
        double s = 0;
        for (int64_t j = 0; j < act_dim; ++j) {
            const double z = (action[r * act_dim + j] - mean[r * act_dim + j]) * std::exp(-log_std[j]);
            s += -0.5 * z * z - log_std[j] - kHalfLog2Pi;
        }
        log_prob[r] = s;
    }
}

// With z = (a - mean) / std: d/dmean = z / std, d/dlog_std = z^2 - 1.
void gaussian_log_prob_backward(double* dmean, double* dlog_std, const double* dlog_prob, const double* action,
                                const double* mean, const double* log_std, int64_t rows, int64_t act_dim) {
    for (int64_t r = 0; r < rows; ++r)
        for (int64_t j = 0; j < act_dim; ++j) {
            const double inv_std = std::exp(-log_std[j]);
            const double z = (action[r * act_dim + j] - mean[r * act_dim + j]) * inv_std;
            if (dmean) dmean[r * act_dim + j] += dlog_prob[r] * z * inv_std;
            if (dlog_std) dlog_std[j] += dlog_prob[r] * (z * z - 1);
        }
}

double clipped_surrogate_forward(const double* log_prob, const double* old_log_prob, const double* advantage,
                                 int64_t rows, double clip) {
    double s = 0;
    for (int64_t r = 0; r < rows; ++r) {
        const double ratio = std::exp(log_prob[r] - old_log_prob[r]);
        s += std::max(-advantage[r] * ratio, -advantage[r] * std::clamp(ratio, 1 - clip, 1 + clip));
    }
    return s / double(rows);
}

// The max picks the unclipped term (gradient -A ratio) unless the clipped one is larger, which
// happens only where the clip is active (gradient 0).
void clipped_surrogate_backward(double* dlog_prob, const double* log_prob, const double* old_log_prob,
                                const double* advantage, int64_t rows, double clip, double dloss) {
    for (int64_t r = 0; r < rows; ++r) {
        const double ratio = std::exp(log_prob[r] - old_log_prob[r]);
        const double unclipped = -advantage[r] * ratio;
        const double clipped = -advantage[r] * std::clamp(ratio, 1 - clip, 1 + clip);
        if (unclipped >= clipped) dlog_prob[r] += dloss * unclipped / double(rows);
    }
}

double value_loss_forward(const double* value, const double* old_value, const double* returns, int64_t rows,
                          double clip) {
    double s = 0;
    for (int64_t r = 0; r < rows; ++r) {
        const double unclipped = (value[r] - returns[r]) * (value[r] - returns[r]);
        if (clip > 0) {
            const double v = old_value[r] + std::clamp(value[r] - old_value[r], -clip, clip);
            s += std::max(unclipped, (v - returns[r]) * (v - returns[r]));
        } else {
            s += unclipped;
        }
    }
    return 0.5 * s / double(rows);
}

void value_loss_backward(double* dvalue, const double* value, const double* old_value, const double* returns,
                         int64_t rows, double clip, double dloss) {
    for (int64_t r = 0; r < rows; ++r) {
        const double err = value[r] - returns[r];
        bool through = true;  // the chosen term moves with value
        if (clip > 0) {
            const double v = old_value[r] + std::clamp(value[r] - old_value[r], -clip, clip);
            through = err * err >= (v - returns[r]) * (v - returns[r]) || std::abs(value[r] - old_value[r]) <= clip;
        }
        if (through) dvalue[r] += dloss * err / double(rows);
    }
}

// ---- the networks ----

ActorCritic::ActorCritic(int64_t obs_dim, int64_t act_dim, int64_t hidden, uint64_t seed) {
    if (obs_dim < 1 || act_dim < 1 || hidden < 1)
        fail("PPO: observation, action and hidden sizes must be positive, not ", obs_dim, ", ", act_dim, ", ", hidden);
    std::tie(actor_, critic_) = actor_critic_layouts(obs_dim, act_dim, hidden);
    params_.assign(log_std_offset() + act_dim, 0.0);
    std::mt19937_64 rng(seed);
    mlp_init(params_.data(), actor_, 0.01, rng);
    mlp_init(params_.data(), critic_, 1.0, rng);
}

std::vector<double> ActorCritic::mean(std::span<const double> obs) const {
    check_width(obs, obs_dim(), "an observation");
    MlpActivations a;
    mlp_forward(params_.data(), actor_, obs.data(), 1, a);
    return a.out;
}

double ActorCritic::value(std::span<const double> obs) const {
    check_width(obs, obs_dim(), "an observation");
    MlpActivations a;
    mlp_forward(params_.data(), critic_, obs.data(), 1, a);
    return a.out[0];
}

ActorCritic::Sample ActorCritic::sample(std::span<const double> obs, std::mt19937_64& rng) const {
    std::normal_distribution<double> normal(0.0, 1.0);
    Sample s;
    const std::vector<double> m = mean(obs);
    const auto ls = log_std();
    s.action = m;
    for (int64_t j = 0; j < act_dim(); ++j) s.action[j] += std::exp(ls[j]) * normal(rng);
    gaussian_log_prob_forward(&s.log_prob, s.action.data(), m.data(), ls.data(), 1, act_dim());
    return s;
}

double ActorCritic::log_prob(std::span<const double> obs, std::span<const double> action) const {
    check_width(action, act_dim(), "an action");
    const std::vector<double> m = mean(obs);
    double lp = 0;
    gaussian_log_prob_forward(&lp, action.data(), m.data(), log_std().data(), 1, act_dim());
    return lp;
}

// ---- normalisers ----

void RunningMoments::update(std::span<const double> x) {
    check_width(x, int64_t(mean.size()), "a sample");
    const double total = count + 1;
    for (size_t i = 0; i < mean.size(); ++i) {
        const double delta = x[i] - mean[i];
        mean[i] += delta / total;
        var[i] = (var[i] * count + delta * delta * count / total) / total;
    }
    count = total;
}

std::vector<double> ObservationNormaliser::normalise(std::span<const double> x, bool update) {
    if (update) moments_.update(x);
    return std::as_const(*this).normalise(x);
}

std::vector<double> ObservationNormaliser::normalise(std::span<const double> x) const {
    check_width(x, int64_t(moments_.mean.size()), "an observation");
    std::vector<double> out(x.size());
    for (size_t i = 0; i < x.size(); ++i)
        out[i] = clip_norm((x[i] - moments_.mean[i]) / std::sqrt(moments_.var[i] + kNormEps));
    return out;
}

double RewardScaler::scale(double reward, bool episode_end) {
    running_return_ = running_return_ * gamma_ + reward;
    moments_.update(std::span<const double>(&running_return_, 1));
    if (episode_end) running_return_ = 0;
    return clip_norm(reward / std::sqrt(moments_.var[0] + kNormEps));
}

// ---- the rollout ----

void RolloutBuffer::add(std::span<const double> obs, std::span<const double> action, double log_prob, double value,
                        double reward, StepEnd end, double next_value) {
    if (int64_t(obs.size()) != obs_dim_ || int64_t(action.size()) != act_dim_)
        fail("PPO rollout: a step of ", obs.size(), " observations and ", action.size(), " actions in a buffer of ",
             obs_dim_, " and ", act_dim_);
    obs_.insert(obs_.end(), obs.begin(), obs.end());
    actions_.insert(actions_.end(), action.begin(), action.end());
    log_probs_.push_back(log_prob);
    values_.push_back(value);
    rewards_.push_back(reward);
    ends_.push_back(end);
    next_values_.push_back(next_value);
}

void RolloutBuffer::clear() {
    for (auto* v : {&obs_, &actions_, &log_probs_, &values_, &rewards_, &next_values_, &advantages_, &returns_})
        v->clear();
    ends_.clear();
}

// Backwards over the steps: delta_t = r_t + gamma V_next - V_t and A_t = delta_t + gamma lambda
// A_{t+1} within an episode. V_next is the next step's value inside an episode, 0 after a terminal
// step, and the stored next_value after a truncated step or at the buffer's end; the chain of
// advantages is cut at every episode end and at the buffer's end.
void RolloutBuffer::compute_advantages(double gamma, double lambda) {
    const int64_t n = size();
    advantages_.assign(n, 0.0);
    returns_.assign(n, 0.0);
    double next_advantage = 0;
    for (int64_t t = n - 1; t >= 0; --t) {
        const bool last = t == n - 1;
        double next_v = 0;
        bool continues = false;
        if (ends_[t] == StepEnd::truncated || (ends_[t] == StepEnd::none && last)) next_v = next_values_[t];
        else if (ends_[t] == StepEnd::none) next_v = values_[t + 1], continues = true;
        const double delta = rewards_[t] + gamma * next_v - values_[t];
        advantages_[t] = delta + (continues ? gamma * lambda * next_advantage : 0.0);
        next_advantage = advantages_[t];
        returns_[t] = advantages_[t] + values_[t];
    }
}

// ---- the loss ----

PpoLoss ppo_loss(const ActorCritic& net, const PpoBatch& b, const PpoConfig& config, std::vector<double>* grad) {
    const int64_t rows = b.rows, act_dim = net.act_dim();
    const double* params = net.parameters().data();
    MlpActivations actor, critic;
    mlp_forward(params, net.actor(), b.obs.data(), rows, actor);
    mlp_forward(params, net.critic(), b.obs.data(), rows, critic);
    std::vector<double> log_prob(rows);
    gaussian_log_prob_forward(log_prob.data(), b.actions.data(), actor.out.data(), net.log_std().data(), rows, act_dim);

    std::vector<double> adv = b.advantages;
    if (config.normalise_advantages && rows > 1) {  // torch's std: the unbiased one
        const double mean = std::accumulate(adv.begin(), adv.end(), 0.0) / double(rows);
        double ss = 0;
        for (double a : adv) ss += (a - mean) * (a - mean);
        const double std = std::sqrt(ss / double(rows - 1));
        for (double& a : adv) a = (a - mean) / (std + 1e-8);
    }

    PpoLoss loss;
    loss.policy = clipped_surrogate_forward(log_prob.data(), b.old_log_probs.data(), adv.data(), rows, config.clip);
    const double value_clip = config.clip_value_loss ? config.clip : 0.0;
    loss.value = value_loss_forward(critic.out.data(), b.old_values.data(), b.returns.data(), rows, value_clip);
    for (double ls : net.log_std()) loss.entropy += 0.5 + kHalfLog2Pi + ls;  // the same for every row
    loss.total = loss.policy - config.entropy_coef * loss.entropy + config.value_coef * loss.value;
    for (int64_t r = 0; r < rows; ++r) {
        const double log_ratio = log_prob[r] - b.old_log_probs[r], ratio = std::exp(log_ratio);
        loss.approx_kl += ((ratio - 1) - log_ratio) / double(rows);
        if (std::abs(ratio - 1) > config.clip) loss.clip_fraction += 1.0 / double(rows);
    }
    if (!grad) return loss;

    double* g = grad->data();
    const int64_t log_std_at = net.log_std_offset();
    std::vector<double> dlog_prob(rows, 0.0), dmean(rows * act_dim, 0.0), dvalue(rows, 0.0);
    clipped_surrogate_backward(dlog_prob.data(), log_prob.data(), b.old_log_probs.data(), adv.data(), rows, config.clip,
                               1.0);
    gaussian_log_prob_backward(dmean.data(), g + log_std_at, dlog_prob.data(), b.actions.data(), actor.out.data(),
                               net.log_std().data(), rows, act_dim);
    for (int64_t j = 0; j < act_dim; ++j) g[log_std_at + j] -= config.entropy_coef;
    value_loss_backward(dvalue.data(), critic.out.data(), b.old_values.data(), b.returns.data(), rows, value_clip,
                        config.value_coef);
    mlp_backward(g, nullptr, dmean.data(), params, net.actor(), actor);
    mlp_backward(g, nullptr, dvalue.data(), params, net.critic(), critic);
    return loss;
}

// ---- the trainer ----

PpoTrainer::PpoTrainer(int64_t obs_dim, int64_t act_dim, const PpoConfig& config, uint64_t seed)
    : config_(config), net_(obs_dim, act_dim, config.hidden, seed), obs_norm_(obs_dim), reward_scale_(config.gamma),
      rng_(seed ^ 0x9e3779b97f4a7c15ULL) {  // a stream apart from the initialisation's
    if (config.minibatches < 1 || config.epochs < 1 || !(config.clip > 0) || !(config.learning_rate > 0))
        fail("PPO: minibatches and epochs must be at least 1, clip and learning rate positive");
}

PpoTrainer::Choice PpoTrainer::explore(std::span<const double> raw_obs) {
    Choice c;
    c.obs = obs_norm_.normalise(raw_obs, true);
    auto s = net_.sample(c.obs, rng_);
    c.action = std::move(s.action);
    c.log_prob = s.log_prob;
    c.value = net_.value(c.obs);
    return c;
}

std::vector<double> PpoTrainer::act(std::span<const double> raw_obs) const {
    return net_.mean(obs_norm_.normalise(raw_obs));
}

double PpoTrainer::value(std::span<const double> raw_obs) const { return net_.value(obs_norm_.normalise(raw_obs)); }

PpoStats PpoTrainer::update(RolloutBuffer& buffer, double progress) {
    const int64_t n = buffer.size();
    if (n == 0) fail("PPO: update on an empty rollout");
    if (buffer.obs_dim() != net_.obs_dim() || buffer.act_dim() != net_.act_dim())
        fail("PPO: a rollout of ", buffer.obs_dim(), " observations and ", buffer.act_dim(),
             " actions for a policy of ", net_.obs_dim(), " and ", net_.act_dim());
    buffer.compute_advantages(config_.gamma, config_.gae_lambda);
    PpoStats stats;
    stats.explained_variance = explained_variance(buffer.values(), buffer.returns());
    progress = std::clamp(progress, 0.0, 1.0);
    stats.learning_rate = config_.learning_rate * (config_.anneal_learning_rate ? 1 - progress : 1.0);
    const int64_t mb_size = std::max<int64_t>(1, n / config_.minibatches);
    const int64_t obs_dim = net_.obs_dim(), act_dim = net_.act_dim();
    std::vector<double> grad(net_.parameters().size());
    PpoBatch b;
    for (int64_t epoch = 0; epoch < config_.epochs; ++epoch) {
        const std::vector<int64_t> order = shuffled(n, rng_);
        double epoch_kl = 0;
        int64_t epoch_batches = 0;
        for (int64_t start = 0; start < n; start += mb_size) {
            const std::span<const int64_t> rows(order.data() + start, size_t(std::min(mb_size, n - start)));
            b.rows = int64_t(rows.size());
            gather_rows(b.obs, buffer.observations(), rows, obs_dim);
            gather_rows(b.actions, buffer.actions(), rows, act_dim);
            gather_rows(b.old_log_probs, buffer.log_probs(), rows, 1);
            gather_rows(b.advantages, buffer.advantages(), rows, 1);
            gather_rows(b.returns, buffer.returns(), rows, 1);
            gather_rows(b.old_values, buffer.values(), rows, 1);
            std::fill(grad.begin(), grad.end(), 0.0);
            const PpoLoss loss = ppo_loss(net_, b, config_, &grad);
            const double norm = clip_gradient_norm(grad, config_.max_grad_norm);
            if (!std::isfinite(loss.total) || !std::isfinite(norm))
                fail("PPO: loss ", loss.total, ", gradient norm ", norm, " (diverged; lower the learning rate)");
            adam_step(adam_, net_.parameters(), grad, stats.learning_rate, config_.adam_eps);
            stats.policy_loss += loss.policy, stats.value_loss += loss.value, stats.entropy += loss.entropy;
            stats.approx_kl += loss.approx_kl, stats.clip_fraction += loss.clip_fraction, stats.grad_norm += norm;
            ++stats.minibatches;
            epoch_kl += loss.approx_kl, ++epoch_batches;
        }
        if (config_.target_kl > 0 && epoch_kl / double(epoch_batches) > config_.target_kl) break;
    }
    const double k = double(stats.minibatches);
    for (double* s : {&stats.policy_loss, &stats.value_loss, &stats.entropy, &stats.approx_kl, &stats.clip_fraction,
                      &stats.grad_norm})
        *s /= k;
    return stats;
}

double PpoTrainer::imitate(std::span<const double> observations, std::span<const double> targets, int64_t epochs,
                           double lr, std::span<const double> returns) {
    const int64_t obs_dim = net_.obs_dim(), act_dim = net_.act_dim();
    const int64_t rows = int64_t(observations.size()) / obs_dim;
    if (rows == 0 || int64_t(observations.size()) != rows * obs_dim || int64_t(targets.size()) != rows * act_dim ||
        (!returns.empty() && int64_t(returns.size()) != rows))
        fail("PPO imitation: ", observations.size(), " observation values, ", targets.size(), " targets and ",
             returns.size(), " returns do not make whole rows of ", obs_dim, " observations and ", act_dim, " actions");
    if (epochs < 1 || !(lr > 0)) fail("PPO imitation: epochs must be at least 1 and the learning rate positive");
    std::vector<double> obs(rows * obs_dim);
    for (int64_t r = 0; r < rows; ++r) obs_norm_.moments().update(observations.subspan(r * obs_dim, obs_dim));
    for (int64_t r = 0; r < rows; ++r) {
        const auto x = obs_norm_.normalise(observations.subspan(r * obs_dim, obs_dim));
        std::copy(x.begin(), x.end(), obs.begin() + r * obs_dim);
    }
    const std::vector<double> all_targets(targets.begin(), targets.end()), all_returns(returns.begin(), returns.end());
    AdamState adam;
    std::vector<double> grad(net_.parameters().size()), x, target, ret, dout;
    MlpActivations actor, critic;
    const double* params = net_.parameters().data();
    for (int64_t epoch = 0; epoch < epochs; ++epoch) {
        const std::vector<int64_t> order = shuffled(rows, rng_);
        for (int64_t start = 0; start < rows; start += kImitationBatch) {
            const std::span<const int64_t> batch(order.data() + start, size_t(std::min(kImitationBatch, rows - start)));
            const int64_t n = int64_t(batch.size());
            gather_rows(x, obs, batch, obs_dim);
            gather_rows(target, all_targets, batch, act_dim);
            std::fill(grad.begin(), grad.end(), 0.0);
            mlp_forward(params, net_.actor(), x.data(), n, actor);
            dout.assign(n * act_dim, 0.0);
            mean_squared_error(actor.out.data(), target.data(), n * act_dim, dout.data());
            mlp_backward(grad.data(), nullptr, dout.data(), params, net_.actor(), actor);
            if (!returns.empty()) {
                gather_rows(ret, all_returns, batch, 1);
                mlp_forward(params, net_.critic(), x.data(), n, critic);
                dout.assign(n, 0.0);
                mean_squared_error(critic.out.data(), ret.data(), n, dout.data());
                mlp_backward(grad.data(), nullptr, dout.data(), params, net_.critic(), critic);
            }
            clip_gradient_norm(grad, config_.max_grad_norm);
            adam_step(adam, net_.parameters(), grad, lr, config_.adam_eps);
        }
    }
    mlp_forward(params, net_.actor(), obs.data(), rows, actor);
    return mean_squared_error(actor.out.data(), all_targets.data(), rows * act_dim, nullptr);
}

// ---- the file ----

void PpoTrainer::save(const std::string& path, const nlohmann::json& meta) const { write_file_atomic(path, file_text(meta, path)); }

std::string PpoTrainer::file_text(const nlohmann::json& meta, const std::string& path) const {
    if (!meta.is_object()) fail(path, ": the controller's meta must be a JSON object");
    nlohmann::ordered_json file;
    file["schema"] = kSchema;
    file["provenance"] = provenance_json(this_run());
    file["obs_dim"] = net_.obs_dim();
    file["act_dim"] = net_.act_dim();
    file["hidden"] = net_.actor().hidden;
    nlohmann::ordered_json params = nlohmann::ordered_json::object();
    const auto& p = net_.parameters();
    for (const auto& t : named_tensors(net_.actor(), net_.critic()))
        params[t.name] = std::vector<double>(p.begin() + t.offset, p.begin() + t.offset + t.numel);
    file["parameters"] = std::move(params);
    file["observation_moments"] = moments_json(obs_norm_.moments());
    file["reward_moments"] = moments_json(reward_scale_.moments());
    file["meta"] = nlohmann::ordered_json::parse(meta.dump());
    return json_file_text(file);
}

PpoTrainer::Loaded PpoTrainer::load(const std::string& path, const PpoConfig& config, uint64_t seed) {
    return from_json(json_read_file(path), path, config, seed);
}

PpoTrainer::Loaded PpoTrainer::from_json(const nlohmann::json& file, const std::string& path, const PpoConfig& config, uint64_t seed) {
    if (!file.is_object()) fail(path, ": not a JSON object");
    const std::string schema = json_get_string(file, "schema", path);
    if (schema != kSchema) fail(path, ": 'schema' is '", schema, "', expected '", kSchema, "'");
    PpoConfig c = config;
    const int64_t obs_dim = read_size(file, "obs_dim", path), act_dim = read_size(file, "act_dim", path);
    c.hidden = read_size(file, "hidden", path);
    const auto params = file.find("parameters");
    if (params == file.end()) fail(path, ": 'parameters' is missing");
    std::vector<double> flat;
    const auto [actor, critic] = actor_critic_layouts(obs_dim, act_dim, c.hidden);
    for (const auto& tensor : named_tensors(actor, critic))
        read_numbers(*params, tensor.name, tensor.numel, cat(path, ": parameters"), flat);
    Loaded out{PpoTrainer(obs_dim, act_dim, c, seed), {}};
    PpoTrainer& t = out.trainer;
    t.net_.parameters() = std::move(flat);
    read_moments(file, "observation_moments", t.obs_norm_.moments(), path);
    read_moments(file, "reward_moments", t.reward_scale_.moments(), path);
    const auto meta = file.find("meta");
    if (meta == file.end() || !meta->is_object()) fail(path, ": 'meta' must be a JSON object");
    out.meta = *meta;
    return out;
}

}  // namespace interp::steer
