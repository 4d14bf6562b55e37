// AdamW against its formula evaluated in double, gradient clipping, and short trainings of the
// policy network: the loss falls on a toy task that needs both the tokens and the projected
// prefix, and one seed gives byte-identical weights run after run, and on 1 or 2 threads.
#include "src/policy/optimizer.h"

#include <cmath>
#include <cstring>
#include <random>

#include <doctest/doctest.h>

using namespace interp::policy;

TEST_CASE("policy AdamW: bias-corrected update, decay on matrices only, as its formula in double") {
    // A 2 x 2 matrix and a 2-vector, as the network lays them out.
    std::vector<TensorEntry> tensors = {{"m", {2, 2}, 0, 4, true}, {"b", {2}, 4, 2, false}};
    AdamWConfig cfg;
    cfg.weight_decay = 0.5;
    AdamW opt(cfg, tensors);
    std::vector<float> p = {0.5f, -1.0f, 2.0f, 0.0f, 1.0f, -0.25f};
    std::vector<double> ref(p.begin(), p.end()), m(6, 0.0), v(6, 0.0);
    const double lr = 0.01;
    for (int t = 1; t <= 3; ++t) {
        std::vector<float> g = {0.1f * t, -0.2f, 0.0f, 3.0f / t, -0.5f, 0.05f * t};
        opt.step(p, g, lr);
        for (int i = 0; i < 6; ++i) {
            m[i] = 0.9 * m[i] + 0.1 * g[i];
            v[i] = 0.95 * v[i] + 0.05 * double(g[i]) * g[i];
            const double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.95, t));
            ref[i] -= lr * (mh / (std::sqrt(vh) + 1e-8) + (i < 4 ? 0.5 * ref[i] : 0.0));
        }
    }
    CHECK(opt.steps() == 3);
    for (int i = 0; i < 6; ++i) {
        CAPTURE(i);
        CHECK(p[i] == doctest::Approx(ref[i]).epsilon(1e-6));
    }
    // Entry 2 of the matrix never had a gradient, so only the decay moved it; the vector's entries
    // do not decay (the reference above skips the decay for i >= 4).
    CHECK(p[2] == doctest::Approx(2.0 * std::pow(1 - lr * 0.5, 3)).epsilon(1e-6));
    std::vector<float> q = {1, 1, 1, 1, 1, 1};
    AdamW still(cfg, tensors);
    still.step(q, std::vector<float>(6, 0.0f), lr);
    CHECK(q[0] == doctest::Approx(1 - lr * 0.5));
    CHECK(q[4] == 1.0f);
    CHECK(q[5] == 1.0f);
}

TEST_CASE("policy gradient clipping: global norm, scaled down only above the ceiling") {
    std::vector<float> g = {3.0f, 4.0f};
    CHECK(clip_gradients(g, 10.0) == doctest::Approx(5.0));
    CHECK(g[0] == 3.0f);
    CHECK(clip_gradients(g, 1.0) == doctest::Approx(5.0));
    CHECK(g[0] == doctest::Approx(0.6));
    CHECK(g[1] == doctest::Approx(0.8));
    CHECK(gradient_norm(g) == doctest::Approx(1.0));
    std::vector<float> h = {3.0f, 4.0f};
    CHECK(clip_gradients(h, 0.0) == doctest::Approx(5.0));
    CHECK(h[1] == 4.0f);
}

namespace {

// A toy next-token task that needs both inputs: BOS, one prefix vector (cos, sin) of a start
// token s's angle, then s, s+1, s+2, ... counting round the vocabulary's 14 ordinary tokens.
// The first token can only be read from the projected prefix; the rest follow from the last one.
Batch counting_batch(const NetworkConfig& c, int64_t B, int64_t T, std::mt19937_64& gen) {
    Batch b;
    b.size = B;
    b.length = T;
    for (int64_t s = 0; s < B; ++s) {
        const int64_t start = static_cast<int64_t>(gen() % 14);
        const double angle = 2 * M_PI * start / 14;
        b.observations.push_back(static_cast<float>(std::cos(angle)));
        b.observations.push_back(static_cast<float>(std::sin(angle)));
        for (int64_t t = 0; t < T; ++t) {
            const int64_t token = 2 + (start + t - 2) % 14;  // position t >= 2 holds start + (t - 2)
            b.tokens.push_back(t == 0 ? 1 : t == 1 ? -1 : token);
            b.targets.push_back(t + 1 < T && t >= 1 ? 2 + (start + t - 1) % 14 : -1);
        }
    }
    return b;
}

struct Trained {
    std::vector<float> params;
    double first_loss = 0, last_loss = 0;
};

Trained train_counting(uint64_t seed, int threads, int steps) {
    NetworkConfig c;
    c.vocab = 16;
    c.d_model = 32;
    c.n_layers = 2;
    c.n_heads = 4;
    c.n_kv_heads = 2;
    c.d_ff = 64;
    c.max_positions = 16;
    c.n_prefix = 1;
    c.obs_dim = 2;
    c.projector_hidden = 16;
    Network<float> net(c);
    net.init(seed);
    AdamW opt(AdamWConfig{}, net.tensors());
    std::mt19937_64 data(seed);
    Trained r;
    for (int step = 0; step < steps; ++step) {
        const Batch b = counting_batch(c, 16, 12, data);
        const double loss = train_step(net, opt, b, 3e-3, threads).loss;
        if (step == 0) r.first_loss = loss;
        r.last_loss = loss;
    }
    r.params = net.parameters();
    return r;
}

}  // namespace

TEST_CASE("policy training: the loss falls on a toy task, and one seed gives byte-identical weights") {
    const Trained a = train_counting(1000, 1, 150), b = train_counting(1000, 1, 150);
    CHECK(a.first_loss == doctest::Approx(std::log(16.0)).epsilon(0.1));  // uniform at init
    CHECK(a.last_loss < 0.1 * a.first_loss);
    REQUIRE(a.params.size() == b.params.size());
    CHECK(std::memcmp(a.params.data(), b.params.data(), a.params.size() * sizeof(float)) == 0);
    const Trained other = train_counting(1001, 1, 150);
    CHECK(std::memcmp(a.params.data(), other.params.data(), a.params.size() * sizeof(float)) != 0);
    const Trained two = train_counting(1000, 2, 150);
    CHECK(std::memcmp(a.params.data(), two.params.data(), a.params.size() * sizeof(float)) == 0);
}

TEST_CASE("policy training: the same bytes on 1 and 2 threads at sizes where OpenBLAS splits its products") {
    NetworkConfig c;
    c.vocab = 64;
    c.d_model = 128;
    c.n_layers = 1;
    c.n_heads = 4;
    c.n_kv_heads = 4;
    c.d_ff = 512;
    c.max_positions = 64;
    Batch b;
    b.size = 8;
    b.length = 64;
    std::mt19937_64 gen(3);
    for (int64_t i = 0; i < b.size * b.length; ++i) {
        b.tokens.push_back(static_cast<int64_t>(gen() % 64));
        b.targets.push_back(static_cast<int64_t>(gen() % 64));
    }
    std::vector<float> result[2];
    for (int threads : {1, 2}) {
        Network<float> net(c);
        net.init(7);
        AdamW opt(AdamWConfig{}, net.tensors());
        for (int step = 0; step < 2; ++step) train_step(net, opt, b, 1e-3, threads);
        result[threads - 1] = net.parameters();
    }
    CHECK(std::memcmp(result[0].data(), result[1].data(), result[0].size() * sizeof(float)) == 0);
}
