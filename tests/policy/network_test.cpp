// The whole policy network's backward pass against central finite differences in double precision
// (tolerances in gradcheck.h): every parameter tensor, a sample of its entries, on a tiny model
// with grouped-query attention, a projected prefix and weighted targets. Then the float network
// the trainer uses against the double one, and its thread-count independence.
#include "src/policy/network.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <doctest/doctest.h>

#include "helpers.h"
#include "policy/gradcheck.h"

using namespace interp::policy;

namespace {

NetworkConfig tiny_config() {
    NetworkConfig c;
    c.vocab = 11;
    c.d_model = 8;
    c.n_layers = 2;
    c.n_heads = 4;
    c.n_kv_heads = 2;
    c.d_ff = 12;
    c.max_positions = 16;
    c.n_prefix = 2;
    c.obs_dim = 3;
    c.projector_hidden = 5;
    return c;
}

// Two sequences of 7: BOS, two prefix slots, four tokens; targets on the tokens (the last position
// of sequence 1 has none, as padding would), with unequal weights.
Batch tiny_batch(const NetworkConfig& c) {
    Batch b;
    b.size = 2;
    b.length = 7;
    b.tokens = {1, -1, -1, 4, 7, 2, 9, 1, -1, -1, 3, 3, 10, 0};
    b.targets = {-1, -1, 4, 7, 2, 9, 5, -1, -1, 3, 3, 10, 0, -1};
    b.weights = {0, 0, 1, 1, 0.5f, 2, 1, 0, 0, 1, 1, 3, 1, 0};
    const auto obs = test::random_values(b.size * c.n_prefix * c.obs_dim, 21);
    b.observations.assign(obs.begin(), obs.end());
    return b;
}

// Parameters at a generic point: weights of unit scale (at the 0.02 of init() the network is
// nearly linear, and second-order terms would go unchecked), norms around 1, biases non-zero.
std::vector<double> generic_parameters(const Network<double>& net, uint64_t seed) {
    std::vector<double> p = test::random_values(static_cast<int64_t>(net.parameters().size()), seed, 0.5);
    for (const auto& t : net.tensors())
        if (t.name.find("norm") != std::string::npos)
            for (int64_t i = 0; i < t.numel; ++i) p[t.offset + i] = 1.0 + 0.3 * p[t.offset + i];
    return p;
}

}  // namespace

TEST_CASE("policy network: tensors in Hugging Face names and order, projector last") {
    Network<float> net(tiny_config());
    const auto& t = net.tensors();
    REQUIRE(t.size() == 1 + 2 * 9 + 2 + 4);
    CHECK(t[0].name == "model.embed_tokens.weight");
    CHECK(t[2].name == "model.layers.0.self_attn.q_proj.weight");
    CHECK(t[3].shape == std::vector<int64_t>{4, 8});  // k_proj: 2 KV heads of head_dim 2
    CHECK(t[9].name == "model.layers.0.mlp.down_proj.weight");
    CHECK(t[9].shape == std::vector<int64_t>{8, 12});
    CHECK(t[19].name == "model.norm.weight");
    CHECK(t[20].name == "lm_head.weight");
    CHECK(t[21].name == "projector.fc1.weight");
    CHECK(t[21].shape == std::vector<int64_t>{5, 3});
    CHECK(t[24].name == "projector.fc2.bias");
    CHECK(t[24].offset + t[24].numel == static_cast<int64_t>(net.parameters().size()));
    CHECK(t[20].matrix);
    CHECK_FALSE(t[19].matrix);
    CHECK_FALSE(t[22].matrix);
}

TEST_CASE("policy network: bad configs and batches are refused with the field named") {
    NetworkConfig c = tiny_config();
    c.n_kv_heads = 3;
    CHECK(test::error_of([&] { Network<float> n(c); }).find("n_kv_heads 3") != std::string::npos);
    c = tiny_config();
    c.n_prefix = 0;
    CHECK(test::error_of([&] { Network<float> n(c); }).find("n_prefix is 0") != std::string::npos);
    Network<float> net(tiny_config());
    Batch b = tiny_batch(tiny_config());
    b.tokens[1] = 3;
    CHECK(test::error_of([&] { net.forward(b); }).find("position 1: token 3 in a prefix slot") != std::string::npos);
    b = tiny_batch(tiny_config());
    b.targets[4] = 11;
    CHECK(test::error_of([&] { net.forward(b); }).find("target 11 outside") != std::string::npos);
    b = tiny_batch(tiny_config());
    b.weights[3] = -1;
    CHECK(test::error_of([&] { net.forward(b); }).find("loss weight -1") != std::string::npos);
    b = tiny_batch(tiny_config());
    b.observations.pop_back();
    CHECK(test::error_of([&] { net.forward(b); }).find("observations need 12") != std::string::npos);
}

TEST_CASE("policy network: every parameter tensor's gradient matches finite differences") {
    const NetworkConfig c = tiny_config();
    const Batch batch = tiny_batch(c);
    Network<double> net(c);
    net.parameters() = generic_parameters(net, 5);
    net.zero_gradients();
    const double loss = net.forward(batch);
    CHECK(loss > 0);
    net.backward(1, 1.0);
    const std::vector<double> analytic = net.gradients();

    std::vector<double>& p = net.parameters();
    auto f = [&] { return net.forward(batch); };
    for (const auto& t : net.tensors()) {
        // Eight random entries and the largest gradient of the tensor.
        std::vector<int64_t> idx = {
            t.offset +
            static_cast<int64_t>(std::max_element(analytic.begin() + t.offset, analytic.begin() + t.offset + t.numel,
                                                  [](double a, double b) { return std::abs(a) < std::abs(b); }) -
                                 analytic.begin() - t.offset)};
        const auto u = test::random_values(8, 100 + t.offset);
        for (double r : u)
            idx.push_back(t.offset + static_cast<int64_t>(std::floor((0.5 + 0.5 * std::erf(r)) * t.numel)) % t.numel);
        test::check_gradient(t.name, p, analytic, f, idx);
    }

    // The prefix embeddings of the forward pass are the projector's output.
    const auto emb = net.project(batch.observations.data(), 1);
    CHECK(emb.size() == 8);
}

TEST_CASE("policy network: float gradients agree with double ones, and are identical on 1 and 2 threads") {
    const NetworkConfig c = tiny_config();
    const Batch batch = tiny_batch(c);
    Network<double> exact(c);
    exact.parameters() = generic_parameters(exact, 6);
    exact.forward(batch);
    exact.backward();
    Network<float> fast(c);
    fast.parameters().assign(exact.parameters().begin(), exact.parameters().end());
    fast.forward(batch);
    fast.backward();
    // Float rounding (2^-24 per operation, amplified by the unit-scale weights over two layers)
    // leaves about 1e-6 of relative error per tensor; 1e-4 would still catch a float-only bug.
    for (const auto& t : fast.tensors()) {
        double err = 0, norm = 0;
        for (int64_t i = t.offset; i < t.offset + t.numel; ++i) {
            err += std::pow(fast.gradients()[i] - exact.gradients()[i], 2);
            norm += std::pow(exact.gradients()[i], 2);
        }
        CAPTURE(t.name);
        CHECK(std::sqrt(err) <= 1e-4 * std::sqrt(norm));
    }
    Network<float> two(c);
    two.parameters() = fast.parameters();
    two.forward(batch, 2);
    two.backward(2);
    CHECK(std::memcmp(two.gradients().data(), fast.gradients().data(), fast.gradients().size() * sizeof(float)) == 0);
    CHECK(std::memcmp(two.logits().data(), fast.logits().data(), fast.logits().size() * sizeof(float)) == 0);
}

TEST_CASE("policy network: backward accumulates, so two half batches add up to the whole batch's gradient") {
    const NetworkConfig c = tiny_config();
    Batch whole = tiny_batch(c);
    whole.weights.clear();
    whole.targets[13] = 4;  // five targets in each sequence, so each half's mean weighs alike
    Network<double> net(c);
    net.parameters() = generic_parameters(net, 8);
    const double loss = net.forward(whole);
    net.backward();
    const std::vector<double> full = net.gradients();

    net.zero_gradients();
    double half_losses = 0;
    for (int64_t s = 0; s < 2; ++s) {
        Batch half;
        half.size = 1;
        half.length = whole.length;
        half.tokens.assign(whole.tokens.begin() + s * 7, whole.tokens.begin() + (s + 1) * 7);
        half.targets.assign(whole.targets.begin() + s * 7, whole.targets.begin() + (s + 1) * 7);
        half.observations.assign(whole.observations.begin() + s * 6, whole.observations.begin() + (s + 1) * 6);
        half_losses += 0.5 * net.forward(half);
        net.backward(1, 0.5);
    }
    CHECK(half_losses == doctest::Approx(loss).epsilon(1e-12));
    double err = 0, norm = 0;
    for (size_t i = 0; i < full.size(); ++i) {
        err = std::max(err, std::abs(net.gradients()[i] - full[i]));
        norm = std::max(norm, std::abs(full[i]));
    }
    CHECK(err <= 1e-12 * norm);
}
