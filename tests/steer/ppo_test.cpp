// src/steer/ppo: every backward against central finite differences (tolerances in
// tests/policy/gradcheck.h), GAE and the normalisers against hand computation, and PPO itself on
// a contextual bandit whose optimal action is known; then behaviour cloning, determinism and the
// controller file.
#include "src/steer/ppo.h"

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "helpers.h"
#include "policy/gradcheck.h"
#include "src/core/error.h"

using namespace interp::steer;
using Vec = std::vector<double>;

namespace {

// With L = sum_i r_i * forward()_i for fixed random r, backward(r, grad) must add dL/dx into
// grad (which starts at 0.25, so that overwriting instead of adding fails).
void check_op(const std::string& op, Vec& x, const std::function<Vec()>& forward,
              const std::function<void(const Vec& dout, Vec& grad)>& backward) {
    const Vec r = test::random_values(int64_t(forward().size()), 99);
    Vec grad(x.size(), 0.25);
    forward();
    backward(r, grad);
    for (double& g : grad) g -= 0.25;
    test::check_gradient(op, x, grad, [&] {
        const Vec out = forward();
        double s = 0;
        for (size_t i = 0; i < out.size(); ++i) s += r[i] * out[i];
        return s;
    });
}

Vec uniform_values(int64_t n, uint64_t seed, double lo, double hi) {
    std::mt19937_64 gen(seed);
    std::uniform_real_distribution<double> u(lo, hi);
    Vec v(n);
    for (double& x : v) x = u(gen);
    return v;
}

// Offsets in [-0.5, 0.5] at least 0.01 away from +-clip and its log-ratio images (the kinks of
// the clipped terms), so that a finite-difference step never crosses one.
Vec offsets_off_kinks(int64_t n, uint64_t seed, const Vec& kinks) {
    Vec v = uniform_values(n, seed, -0.5, 0.5);
    for (double& x : v)
        for (double k : kinks)
            if (std::abs(x - k) < 0.01) x = k + (x < k ? -0.02 : 0.02);
    return v;
}

}  // namespace

TEST_CASE("ppo ops: tanh gradient") {
    Vec x = test::random_values(7, 1, 1.5), out(7);
    check_op(
        "tanh", x,
        [&] {
            tanh_forward(out.data(), x.data(), 7);
            return out;
        },
        [&](const Vec& dout, Vec& g) { tanh_backward(g.data(), dout.data(), out.data(), 7); });
}

TEST_CASE("ppo ops: MLP gradients, parameters and input") {
    const MlpLayout layout{3, 5, 2, 4};  // at an offset inside a bigger buffer, as the critic is
    const int64_t rows = 4;
    Vec params = test::random_values(layout.offset + layout.size() + 3, 2, 0.7);
    Vec x = test::random_values(rows * layout.in, 3);
    MlpActivations act;
    auto forward = [&] {
        mlp_forward(params.data(), layout, x.data(), rows, act);
        return act.out;
    };
    check_op("mlp: dparams", params, forward, [&](const Vec& dout, Vec& g) {
        Vec dx(x.size(), 0.0);
        mlp_backward(g.data(), dx.data(), dout.data(), params.data(), layout, act);
    });
    check_op("mlp: dx", x, forward, [&](const Vec& dout, Vec& g) {
        Vec dparams(params.size(), 0.0);
        mlp_backward(dparams.data(), g.data(), dout.data(), params.data(), layout, act);
    });
}

TEST_CASE("ppo ops: Gaussian log-prob gradients, mean and log-std") {
    const int64_t rows = 5, dim = 3;
    Vec action = test::random_values(rows * dim, 4), mean = test::random_values(rows * dim, 5);
    Vec log_std = test::random_values(dim, 6, 0.5), lp(rows);
    auto forward = [&] {
        gaussian_log_prob_forward(lp.data(), action.data(), mean.data(), log_std.data(), rows, dim);
        return lp;
    };
    check_op("log-prob: dmean", mean, forward, [&](const Vec& dout, Vec& g) {
        gaussian_log_prob_backward(g.data(), nullptr, dout.data(), action.data(), mean.data(), log_std.data(), rows,
                                   dim);
    });
    check_op("log-prob: dlog_std", log_std, forward, [&](const Vec& dout, Vec& g) {
        gaussian_log_prob_backward(nullptr, g.data(), dout.data(), action.data(), mean.data(), log_std.data(), rows,
                                   dim);
    });
    // And the value itself: log N(1; 0, e^2) in one dimension.
    double one = 0;
    const double a = 1, m = 0, s = 1;
    gaussian_log_prob_forward(&one, &a, &m, &s, 1, 1);
    CHECK(one == doctest::Approx(-0.5 / std::exp(2.0) - 1 - 0.5 * std::log(2 * M_PI)).epsilon(1e-12));
}

TEST_CASE("ppo ops: clipped surrogate gradient, clipped and unclipped rows, away from the kinks") {
    const int64_t rows = 24;
    const double clip = 0.2;
    const Vec old_lp = test::random_values(rows, 7);
    const Vec shift = offsets_off_kinks(rows, 8, {std::log(1 - clip), std::log(1 + clip)});
    Vec lp(rows), adv = test::random_values(rows, 9);
    for (int64_t r = 0; r < rows; ++r) lp[r] = old_lp[r] + shift[r];
    int clipped = 0;
    for (int64_t r = 0; r < rows; ++r) clipped += std::abs(std::exp(shift[r]) - 1) > clip;
    CHECK(clipped > 3);  // both branches are exercised
    CHECK(clipped < rows - 3);
    Vec g(rows, 0.0);
    clipped_surrogate_backward(g.data(), lp.data(), old_lp.data(), adv.data(), rows, clip, 1.0);
    test::check_gradient("surrogate", lp, g,
                         [&] { return clipped_surrogate_forward(lp.data(), old_lp.data(), adv.data(), rows, clip); });
    // A hand value: ratio e^0.5 > 1.2 with A = 1 takes the clipped term -1.2; ratio 1 with A = -2 gives 2.
    const Vec l2 = {0.5, 0.0}, o2 = {0.0, 0.0}, a2 = {1.0, -2.0};
    CHECK(clipped_surrogate_forward(l2.data(), o2.data(), a2.data(), 2, clip) == doctest::Approx((-1.2 + 2.0) / 2));
}

TEST_CASE("ppo ops: value loss gradient, clipped and unclipped") {
    const int64_t rows = 24;
    const Vec old_v = test::random_values(rows, 10), returns = test::random_values(rows, 11);
    for (double clip : {0.2, 0.0}) {
        CAPTURE(clip);
        const Vec shift = offsets_off_kinks(rows, 12, {-0.2, 0.2});
        Vec v(rows);
        for (int64_t r = 0; r < rows; ++r) v[r] = old_v[r] + shift[r];
        Vec g(rows, 0.0);
        value_loss_backward(g.data(), v.data(), old_v.data(), returns.data(), rows, clip, 0.7);
        test::check_gradient("value loss", v, g, [&] {
            return 0.7 * value_loss_forward(v.data(), old_v.data(), returns.data(), rows, clip);
        });
    }
    // By hand: v moved 0.5 past v_old = 0 toward R = 1: the clipped term (0.2 - 1)^2 is the larger.
    const double v = 0.5, vo = 0, R = 1;
    CHECK(value_loss_forward(&v, &vo, &R, 1, 0.2) == doctest::Approx(0.5 * 0.64));
    CHECK(value_loss_forward(&v, &vo, &R, 1, 0.0) == doctest::Approx(0.5 * 0.25));
}

TEST_CASE("ppo loss: gradient w.r.t. every parameter (actor, critic, log-std), with entropy") {
    const int64_t obs_dim = 3, act_dim = 2, rows = 16;
    PpoConfig config;
    config.hidden = 6;
    config.entropy_coef = 0.01;
    ActorCritic net(obs_dim, act_dim, config.hidden, 5);
    // Random parameters of order 1 (the init's head gain 0.01 would leave the actor nearly flat),
    // and a log-std away from 0.
    net.parameters() = test::random_values(int64_t(net.parameters().size()), 13, 0.6);
    PpoBatch b;
    b.rows = rows;
    b.obs = test::random_values(rows * obs_dim, 14);
    b.actions = test::random_values(rows * act_dim, 15);
    b.advantages = test::random_values(rows, 16);
    b.returns = test::random_values(rows, 17);
    // Old log-probs and values offset from the current ones away from the clip kinks.
    const Vec lp_shift = offsets_off_kinks(rows, 18, {std::log(0.8), std::log(1.2)});
    const Vec v_shift = offsets_off_kinks(rows, 19, {-0.2, 0.2});
    for (int64_t r = 0; r < rows; ++r) {
        const std::span<const double> o(b.obs.data() + r * obs_dim, obs_dim),
            a(b.actions.data() + r * act_dim, act_dim);
        b.old_log_probs.push_back(net.log_prob(o, a) - lp_shift[r]);
        b.old_values.push_back(net.value(o) - v_shift[r]);
    }
    Vec grad(net.parameters().size(), 0.0);
    const PpoLoss loss = ppo_loss(net, b, config, &grad);
    CHECK(loss.clip_fraction > 0.1);
    CHECK(loss.clip_fraction < 0.9);
    CHECK(std::abs(loss.total - (loss.policy - 0.01 * loss.entropy + 0.5 * loss.value)) < 1e-12);
    test::check_gradient("ppo loss", net.parameters(), grad, [&] { return ppo_loss(net, b, config, nullptr).total; });
    // Every block is reached: the actor, the critic and the log-std all get gradient.
    auto block_norm = [&](int64_t from, int64_t n) {
        double s = 0;
        for (int64_t i = from; i < from + n; ++i) s += grad[i] * grad[i];
        return s;
    };
    CHECK(block_norm(net.actor().offset, net.actor().size()) > 0);
    CHECK(block_norm(net.critic().offset, net.critic().size()) > 0);
    CHECK(block_norm(net.log_std_offset(), act_dim) > 0);
}

TEST_CASE("ppo: GAE with a terminal step, a truncated step and a rollout ending mid-episode") {
    RolloutBuffer buf(1, 1);
    const double o = 0, a = 0;
    // step: reward, value, end, next_value
    buf.add({&o, 1}, {&a, 1}, 0, 0.5, 1.0, StepEnd::none, 9);        // 0
    buf.add({&o, 1}, {&a, 1}, 0, 0.25, 2.0, StepEnd::terminal, 9);   // 1: success, no bootstrap
    buf.add({&o, 1}, {&a, 1}, 0, 1.0, 0.5, StepEnd::none, 9);        // 2
    buf.add({&o, 1}, {&a, 1}, 0, 2.0, 1.5, StepEnd::truncated, 3.0); // 3: bootstrap from 3.0
    buf.add({&o, 1}, {&a, 1}, 0, -1.0, 0.0, StepEnd::none, 4.0);     // 4: rollout ends, bootstrap 4.0
    const double g = 0.9, l = 0.8;
    buf.compute_advantages(g, l);
    const double a4 = 0.0 + g * 4.0 - (-1.0);
    const double a3 = 1.5 + g * 3.0 - 2.0;
    const double a2 = (0.5 + g * 2.0 - 1.0) + g * l * a3;
    const double a1 = 2.0 - 0.25;
    const double a0 = (1.0 + g * 0.25 - 0.5) + g * l * a1;
    const Vec expected = {a0, a1, a2, a3, a4}, values = {0.5, 0.25, 1.0, 2.0, -1.0};
    for (int t = 0; t < 5; ++t) {
        CAPTURE(t);
        CHECK(buf.advantages()[t] == doctest::Approx(expected[t]).epsilon(1e-14));
        CHECK(buf.returns()[t] == doctest::Approx(expected[t] + values[t]).epsilon(1e-14));
    }
}

TEST_CASE("ppo: observation moments equal the batch formula with the 1e-4 prior, reward scale resets per episode") {
    const Vec xs = {1.0, 4.0, -2.0, 7.5, 0.25};
    ObservationNormaliser norm(1);
    for (double x : xs) norm.normalise({&x, 1}, true);
    const double eps = 1e-4, n = double(xs.size());
    double sum = 0, ss = 0;
    for (double x : xs) sum += x;
    const double mx = sum / n;
    for (double x : xs) ss += (x - mx) * (x - mx);
    const double mean = sum / (n + eps), var = (eps * 1.0 + ss + mx * mx * eps * n / (n + eps)) / (n + eps);
    CHECK(norm.moments().mean[0] == doctest::Approx(mean).epsilon(1e-12));
    CHECK(norm.moments().var[0] == doctest::Approx(var).epsilon(1e-12));
    const double big = 1e6;
    CHECK(norm.normalise({&big, 1})[0] == 10.0);  // clipped

    // Rewards 1, 1 (episode ends), 1: the discounted returns folded in are 1, 1.5, 1 (reset), so
    // the third reward is scaled by the std of {1, 1.5, 1} with the prior.
    RewardScaler scale(0.5);
    scale.scale(1, false);
    scale.scale(1, true);
    const double third = scale.scale(1, false);
    RunningMoments expect(1);
    for (double r : {1.0, 1.5, 1.0}) expect.update({&r, 1});
    CHECK(third == doctest::Approx(1 / std::sqrt(expect.var[0] + 1e-8)).epsilon(1e-12));
}

namespace {

// A contextual bandit with a known optimum: observation x in [-1, 1]^2 (presented raw as 3x + 1,
// for the normaliser to undo), optimal action a*(x) = (0.6 + 0.5 x0, -0.4 + 0.3 x1), reward
// -|a - a*|^2; every episode is one step and ends terminal.
struct Bandit {
    std::mt19937_64 rng{77};
    std::uniform_real_distribution<double> u{-1, 1};
    Vec x = {0, 0};
    Vec observe() {
        x = {u(rng), u(rng)};
        return {3 * x[0] + 1, 3 * x[1] + 1};
    }
    static Vec optimum(const Vec& x) { return {0.6 + 0.5 * x[0], -0.4 + 0.3 * x[1]}; }
    double reward(const Vec& a) const {
        const Vec best = optimum(x);
        return -((a[0] - best[0]) * (a[0] - best[0]) + (a[1] - best[1]) * (a[1] - best[1]));
    }
};

// Mean reward of the trainer's deterministic action over fixed contexts.
double greedy_return(const PpoTrainer& trainer) {
    Bandit b;
    b.rng.seed(5);
    double s = 0;
    for (int i = 0; i < 200; ++i) {
        const Vec obs = b.observe();
        s += b.reward(trainer.act(obs));
    }
    return s / 200;
}

// Fills a rollout of `steps` bandit pulls with the trainer's exploration.
double collect(PpoTrainer& trainer, Bandit& bandit, RolloutBuffer& buf, int64_t steps) {
    double total = 0;
    for (int64_t i = 0; i < steps; ++i) {
        const Vec obs = bandit.observe();
        const auto c = trainer.explore(obs);
        const double r = bandit.reward(c.action);
        total += r;
        buf.add(c.obs, c.action, c.log_prob, c.value, trainer.rewards().scale(r, true), StepEnd::terminal, 0);
    }
    return total / double(steps);
}

PpoConfig bandit_config() {
    PpoConfig c;
    c.steps_per_rollout = 256;
    c.minibatches = 4;
    c.learning_rate = 3e-3;
    return c;
}

}  // namespace

TEST_CASE("ppo: learns a contextual bandit's known optimal action") {
    const PpoConfig config = bandit_config();
    PpoTrainer trainer(2, 2, config, 3);
    Bandit bandit;
    RolloutBuffer buf(2, 2);
    const double start = greedy_return(trainer);
    const int iterations = 40;
    double first_rollout = 0, last_rollout = 0;
    PpoStats stats;
    for (int it = 0; it < iterations; ++it) {
        buf.clear();
        const double r = collect(trainer, bandit, buf, config.steps_per_rollout);
        if (it == 0) first_rollout = r;
        last_rollout = r;
        stats = trainer.update(buf, double(it) / iterations);
    }
    const double end = greedy_return(trainer);
    MESSAGE("bandit: greedy return ", start, " -> ", end, ", rollout return ", first_rollout, " -> ", last_rollout,
            ", log-std ", trainer.policy().log_std()[0], " ", trainer.policy().log_std()[1], ", explained variance ",
            stats.explained_variance);
    // The optimum's return is 0; the untrained mean (about 0) loses |a*|^2 ~ 0.6 on average.
    CHECK(start < -0.4);
    CHECK(end > -0.01);
    CHECK(last_rollout > first_rollout + 1.0);  // exploration narrowed too (std 1 costs 2 per pull)
    // The mean action is near the optimum at a few contexts.
    for (const Vec& x : {Vec{0, 0}, Vec{0.8, -0.5}, Vec{-0.7, 0.9}}) {
        const Vec a = trainer.act(Vec{3 * x[0] + 1, 3 * x[1] + 1}), best = Bandit::optimum(x);
        CAPTURE(x[0]);
        CAPTURE(x[1]);
        CHECK(std::abs(a[0] - best[0]) < 0.1);
        CHECK(std::abs(a[1] - best[1]) < 0.1);
    }
    CHECK(stats.approx_kl >= 0);
    CHECK(std::isfinite(stats.explained_variance));
}

TEST_CASE("ppo: imitate() fits the actor mean to a linear mapping, and the critic to given returns") {
    PpoTrainer trainer(3, 2, PpoConfig{}, 11);
    const int64_t rows = 512;
    const Vec x = uniform_values(rows * 3, 21, -2, 5);
    auto target_of = [](const double* o) { return Vec{0.3 * o[0] - 0.2 * o[1] + 0.1, 0.05 * o[2] - 0.4}; };
    Vec targets;
    for (int64_t r = 0; r < rows; ++r) {
        const Vec t = target_of(&x[r * 3]);
        targets.insert(targets.end(), t.begin(), t.end());
    }
    Vec returns;  // and the critic to returns linear in the observation
    for (int64_t r = 0; r < rows; ++r) returns.push_back(0.5 * x[r * 3] - 1);
    const double before = trainer.imitate(x, targets, 1, 1e-9);  // a negligible step: the start
    const double mse = trainer.imitate(x, targets, 150, 1e-3, returns);
    MESSAGE("imitate: MSE ", before, " -> ", mse);
    CHECK(before > 0.1);
    CHECK(mse < 1e-3);
    const Vec fresh = uniform_values(3 * 20, 22, -1.5, 4.5);
    for (int i = 0; i < 20; ++i) {
        const Vec a = trainer.act(std::span<const double>(&fresh[i * 3], 3)), t = target_of(&fresh[i * 3]);
        CHECK(std::abs(a[0] - t[0]) < 0.08);
        CHECK(std::abs(a[1] - t[1]) < 0.08);
        CHECK(std::abs(trainer.value(std::span<const double>(&fresh[i * 3], 3)) - (0.5 * fresh[i * 3] - 1)) < 0.1);
    }
}

TEST_CASE("ppo: two trainers from one seed give identical parameters after an update, another seed does not") {
    auto train = [](uint64_t seed) {
        PpoConfig config = bandit_config();
        PpoTrainer trainer(2, 2, config, seed);
        Bandit bandit;
        RolloutBuffer buf(2, 2);
        collect(trainer, bandit, buf, config.steps_per_rollout);
        trainer.update(buf, 0);
        return trainer.policy().parameters();
    };
    const Vec a = train(8), b = train(8), c = train(9);
    CHECK(a == b);
    CHECK(a != c);
    CHECK(a != ActorCritic(2, 2, 64, 8).parameters());  // the update did move them
}

TEST_CASE("ppo: save and load round trip, and bad controller files refused with one line") {
    test::TempDir dir;
    const std::string path = (dir / "rl.json").string();
    PpoTrainer trainer(3, 2, PpoConfig{}, 4);
    const Vec x = uniform_values(64 * 3, 31, -1, 3), targets = uniform_values(64 * 2, 32, -0.5, 0.5);
    trainer.imitate(x, targets, 3, 1e-3);
    for (double r : {0.5, 1.0, 2.0}) trainer.rewards().scale(r, false);
    trainer.save(path, {{"concept", "height"}, {"set", "abc123"}});

    const auto loaded = PpoTrainer::load(path);
    CHECK(loaded.meta["concept"] == "height");
    CHECK(loaded.meta["set"] == "abc123");
    CHECK(loaded.trainer.policy().parameters() == trainer.policy().parameters());
    CHECK(loaded.trainer.observations().moments().mean == trainer.observations().moments().mean);
    CHECK(loaded.trainer.observations().moments().count == trainer.observations().moments().count);
    for (int i = 0; i < 10; ++i) {
        const std::span<const double> o(&x[i * 3], 3);
        CHECK(loaded.trainer.act(o) == trainer.act(o));
        CHECK(loaded.trainer.value(o) == trainer.value(o));
    }

    const std::string text = test::read_file(path);
    auto refusal = [&](const std::string& content) {
        const std::string bad = (dir / "bad.json").string();
        test::write_file(bad, content);
        const std::string err = test::error_of([&] { PpoTrainer::load(bad); });
        CAPTURE(err);
        CHECK(err.rfind(bad + ": ", 0) == 0);
        CHECK(err.find('\n') == std::string::npos);
        return err;
    };
    CHECK(refusal(text.substr(0, text.size() / 2)).find("not valid JSON") != std::string::npos);
    nlohmann::json j = nlohmann::json::parse(text);
    j["schema"] = "interp.rl/0";
    CHECK(refusal(j.dump()).find("schema") != std::string::npos);
    j = nlohmann::json::parse(text);
    j["parameters"]["critic.2.weight"].erase(3);
    CHECK(refusal(j.dump()).find("critic.2.weight") != std::string::npos);
    j = nlohmann::json::parse(text);
    j["observation_moments"].erase("var");
    CHECK(refusal(j.dump()).find("observation_moments: 'var' is missing") != std::string::npos);
    j = nlohmann::json::parse(text);
    j["act_dim"] = 0;
    CHECK(refusal(j.dump()).find("act_dim") != std::string::npos);
}

TEST_CASE("ppo: orthogonal initialisation with CleanRL's gains, log-std 0, a pure function of the seed") {
    const ActorCritic net(3, 2, 8, 1);
    const auto& p = net.parameters();
    // W^T W = gain^2 I for a tall matrix (the first layer, [8, 3]), W W^T = gain^2 I for a wide one
    // (the actor's head, [2, 8]).
    auto gram = [&](int64_t at, int64_t rows, int64_t cols, bool tall, int64_t i, int64_t j) {
        double s = 0;
        if (tall)
            for (int64_t r = 0; r < rows; ++r) s += p[at + r * cols + i] * p[at + r * cols + j];
        else
            for (int64_t c = 0; c < cols; ++c) s += p[at + i * cols + c] * p[at + j * cols + c];
        return s;
    };
    const int64_t w1 = net.actor().offset, w3 = w1 + 8 * 3 + 8 + 8 * 8 + 8;
    for (int64_t i = 0; i < 3; ++i)
        for (int64_t j = 0; j < 3; ++j)
            CHECK(gram(w1, 8, 3, true, i, j) == doctest::Approx(i == j ? 2.0 : 0.0).epsilon(1e-12));
    for (int64_t i = 0; i < 2; ++i)
        for (int64_t j = 0; j < 2; ++j)
            CHECK(gram(w3, 2, 8, false, i, j) == doctest::Approx(i == j ? 1e-4 : 0.0).epsilon(1e-12));
    CHECK(p[w1 + 8 * 3] == 0.0);  // biases start at 0
    for (double ls : net.log_std()) CHECK(ls == 0.0);
    CHECK(ActorCritic(3, 2, 8, 1).parameters() == p);
    CHECK(ActorCritic(3, 2, 8, 2).parameters() != p);
}

namespace {

// A point on a line, to be driven to 0: observation [position, t / T], action the velocity
// clipped to [-1, 1] (the buffer keeps it unclipped), position += 0.25 * action, reward
// -|position|. An episode is truncated after 8 steps, or ends terminal (reward +1) once within
// 0.05 of the target. The optimum is full speed toward 0.
struct Point {
    std::mt19937_64 rng{91};
    double position = 0;
    int step = 0;
    static constexpr int kHorizon = 8;
    void reset() {
        position = std::uniform_real_distribution<double>(-1.5, 1.5)(rng);
        step = 0;
    }
    Vec observe() const { return {position, double(step) / kHorizon}; }
    // Returns the reward; sets `end`.
    double act(double action, StepEnd& end) {
        position += 0.25 * std::clamp(action, -1.0, 1.0);
        ++step;
        const bool reached = std::abs(position) < 0.05;
        end = reached ? StepEnd::terminal : step == kHorizon ? StepEnd::truncated : StepEnd::none;
        return reached ? 1.0 : -std::abs(position);
    }
};

}  // namespace

TEST_CASE("ppo: drives a point to its target over episodes cut by success and by the step limit") {
    PpoConfig config = bandit_config();
    config.steps_per_rollout = 512;
    config.minibatches = 8;
    PpoTrainer trainer(2, 1, config, 6);
    Point point;
    point.reset();
    RolloutBuffer buf(2, 1);
    const int iterations = 30;
    std::vector<double> episode_returns;
    double episode_return = 0, first = 0, last = 0;
    int terminal = 0, truncated = 0;
    for (int it = 0; it < iterations; ++it) {
        buf.clear();
        episode_returns.clear();
        for (int64_t i = 0; i < config.steps_per_rollout; ++i) {
            const auto c = trainer.explore(point.observe());
            StepEnd end;
            const double r = point.act(c.action[0], end);
            episode_return += r;
            const double next_value = trainer.value(point.observe());
            buf.add(c.obs, c.action, c.log_prob, c.value, trainer.rewards().scale(r, end != StepEnd::none), end,
                    next_value);
            if (end != StepEnd::none) {
                terminal += end == StepEnd::terminal, truncated += end == StepEnd::truncated;
                episode_returns.push_back(episode_return);
                episode_return = 0;
                point.reset();
            }
        }
        trainer.update(buf, double(it) / iterations);
        double mean = 0;
        for (double r : episode_returns) mean += r / double(episode_returns.size());
        (it == 0 ? first : last) = mean;
    }
    const double far = trainer.act(Vec{1.2, 0.0})[0], near_left = trainer.act(Vec{-1.0, 0.25})[0];
    MESSAGE("point: episode return ", first, " -> ", last, ", action at +1.2: ", far, ", at -1.0: ", near_left,
            ", episodes ended by success ", terminal, ", by the step limit ", truncated);
    CHECK(terminal > 100);  // both kinds of episode end occur
    CHECK(truncated > 100);
    CHECK(last > first + 1.0);
    CHECK(far < -0.8);  // full speed toward 0 (the clip makes anything below -1 the same)
    CHECK(near_left > 0.8);
}
