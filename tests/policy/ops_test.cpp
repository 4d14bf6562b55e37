// Every operation of src/policy/ops.h against central finite differences in double precision
// (tolerances in gradcheck.h), each on its own, with every entry of every input checked.
#include "src/policy/ops.h"

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "policy/gradcheck.h"

using namespace interp::policy;
using Vec = std::vector<double>;

namespace {

struct Input {
    std::string name;
    Vec* x;
    Vec* grad;
};

// With L = sum_i r_i * forward()_i for fixed random r: backward(r) must add dL/dx into each
// input's gradient buffer. The buffers start at 0.25, not 0, so an operation that overwrites
// instead of accumulating fails too.
void check_op(const std::string& op, const std::vector<Input>& inputs, const std::function<Vec()>& forward,
              const std::function<void(const Vec& dout)>& backward) {
    const Vec r = test::random_values(static_cast<int64_t>(forward().size()), 99);
    for (const auto& in : inputs) in.grad->assign(in.x->size(), 0.25);
    forward();  // the activations backward reads are those of the unperturbed inputs
    backward(r);
    auto loss = [&] {
        const Vec out = forward();
        double s = 0;
        for (size_t i = 0; i < out.size(); ++i) s += r[i] * out[i];
        return s;
    };
    for (const auto& in : inputs) {
        Vec analytic = *in.grad;
        for (double& g : analytic) g -= 0.25;
        test::check_gradient(op + ": d" + in.name, *in.x, analytic, loss);
    }
}

}  // namespace

TEST_CASE("policy ops: embedding gradient, repeated ids accumulate and prefix rows (id -1) are skipped") {
    const int64_t V = 5, d = 3;
    const std::vector<int64_t> ids = {2, -1, 0, 2, 4};
    const int64_t rows = static_cast<int64_t>(ids.size());
    Vec table = test::random_values(V * d, 1), dtable;
    auto forward = [&] {
        Vec out(rows * d, 7.0);
        embedding_forward<double>(out.data(), ids.data(), table.data(), rows, d);
        CHECK(out[1 * d] == 7.0);  // the prefix row is left alone
        return out;
    };
    check_op("embedding", {{"table", &table, &dtable}}, forward,
             [&](const Vec& dout) { embedding_backward<double>(dtable.data(), dout.data(), ids.data(), rows, d); });
}

TEST_CASE("policy ops: rmsnorm gradients (input and weight)") {
    const int64_t rows = 3, d = 5;
    Vec x = test::random_values(rows * d, 2), w = test::random_values(d, 3), dx, dw, rstd(rows);
    auto forward = [&] {
        Vec out(rows * d);
        rmsnorm_forward<double>(out.data(), rstd.data(), x.data(), w.data(), rows, d, 1e-5);
        return out;
    };
    check_op("rmsnorm", {{"x", &x, &dx}, {"w", &w, &dw}}, forward, [&](const Vec& dout) {
        rmsnorm_backward<double>(dx.data(), dw.data(), dout.data(), x.data(), w.data(), rstd.data(), rows, d);
    });
}

TEST_CASE("policy ops: linear gradients, with and without bias") {
    const int64_t N = 4, in = 3, out = 5;
    Vec x = test::random_values(N * in, 4), W = test::random_values(out * in, 5), b = test::random_values(out, 6);
    Vec dx, dW, db;
    for (bool bias : {true, false}) {
        CAPTURE(bias);
        auto forward = [&] {
            Vec y(N * out);
            linear_forward<double>(y.data(), x.data(), W.data(), bias ? b.data() : nullptr, N, in, out);
            return y;
        };
        std::vector<Input> inputs = {{"x", &x, &dx}, {"W", &W, &dW}};
        if (bias) inputs.push_back({"bias", &b, &db});
        check_op("linear", inputs, forward, [&](const Vec& dy) {
            linear_backward<double>(dx.data(), dW.data(), bias ? db.data() : nullptr, dy.data(), x.data(), W.data(), N,
                                    in, out);
        });
    }
}

TEST_CASE("policy ops: rope is rotate_half at position t, and its gradient is the inverse rotation") {
    const int64_t B = 2, T = 3, heads = 2, hd = 4, half = hd / 2;
    Vec cos(T * half), sin(T * half);
    rope_tables<double>(cos.data(), sin.data(), T, hd, 10000.0);
    Vec x = test::random_values(B * T * heads * hd, 7), dx;
    auto forward = [&] {
        Vec y(x.size());
        rope_forward<double>(y.data(), x.data(), cos.data(), sin.data(), B, T, heads, hd);
        return y;
    };
    // Position t, pair i = (i, i + half), frequency 10000^(-2i/hd): y_i = x_i cos - x_{i+half} sin.
    const Vec y = forward();
    for (int64_t t = 0; t < T; ++t)
        for (int64_t i = 0; i < half; ++i) {
            const double angle = t * std::pow(10000.0, -2.0 * i / hd);
            const int64_t base = ((1 * T + t) * heads + 1) * hd;  // sequence 1, head 1
            CHECK(y[base + i] == doctest::Approx(x[base + i] * std::cos(angle) - x[base + i + half] * std::sin(angle)));
            CHECK(y[base + i + half] ==
                  doctest::Approx(x[base + i + half] * std::cos(angle) + x[base + i] * std::sin(angle)));
        }
    check_op("rope", {{"x", &x, &dx}}, forward, [&](const Vec& dy) {
        rope_backward<double>(dx.data(), dy.data(), cos.data(), sin.data(), B, T, heads, hd);
    });
}

TEST_CASE("policy ops: causal grouped-query attention gradients (q, k, v), same result on 1 and 3 threads") {
    const AttentionShape s{2, 5, 4, 2, 3};  // B, T, n_heads, n_kv_heads, head_dim
    const int64_t qn = s.B * s.T * s.n_heads * s.head_dim, kn = s.B * s.T * s.n_kv_heads * s.head_dim;
    Vec q = test::random_values(qn, 8), k = test::random_values(kn, 9), v = test::random_values(kn, 10);
    Vec dq, dk, dv, att(s.B * s.n_heads * s.T * s.T);
    for (int threads : {1, 3}) {
        CAPTURE(threads);
        auto forward = [&] {
            Vec out(qn);
            attention_forward<double>(out.data(), att.data(), q.data(), k.data(), v.data(), s, threads);
            return out;
        };
        // Causality: position 0 of every head attends only to itself, so its output is its value row.
        const Vec out = forward();
        for (int64_t h = 0; h < s.n_heads; ++h)
            for (int64_t i = 0; i < s.head_dim; ++i)
                CHECK(out[h * s.head_dim + i] == doctest::Approx(v[(h / 2) * s.head_dim + i]));
        check_op("attention", {{"q", &q, &dq}, {"k", &k, &dk}, {"v", &v, &dv}}, forward, [&](const Vec& dout) {
            attention_backward<double>(dq.data(), dk.data(), dv.data(), dout.data(), att.data(), q.data(), k.data(),
                                       v.data(), s, threads);
        });
    }
}

TEST_CASE("policy ops: swiglu, gelu and residual gradients") {
    const int64_t n = 9;
    Vec g = test::random_values(n, 11, 2.0), u = test::random_values(n, 12), dg, du;
    check_op(
        "swiglu", {{"gate", &g, &dg}, {"up", &u, &du}},
        [&] {
            Vec out(n);
            swiglu_forward<double>(out.data(), g.data(), u.data(), n);
            return out;
        },
        [&](const Vec& dout) { swiglu_backward<double>(dg.data(), du.data(), dout.data(), g.data(), u.data(), n); });

    Vec x = test::random_values(n, 13, 2.0), dx;
    check_op(
        "gelu", {{"x", &x, &dx}},
        [&] {
            Vec out(n);
            gelu_forward<double>(out.data(), x.data(), n);
            return out;
        },
        [&](const Vec& dout) { gelu_backward<double>(dx.data(), dout.data(), x.data(), n); });
    Vec one = {1.0}, y1(1);
    gelu_forward<double>(y1.data(), one.data(), 1);
    CHECK(y1[0] == doctest::Approx(0.8413447460685429));  // 1 * Phi(1)

    Vec a = test::random_values(n, 14), b = test::random_values(n, 15), da, db;
    check_op(
        "residual", {{"a", &a, &da}, {"b", &b, &db}},
        [&] {
            Vec out(n);
            residual_forward<double>(out.data(), a.data(), b.data(), n);
            return out;
        },
        [&](const Vec& dout) { residual_backward<double>(da.data(), db.data(), dout.data(), n); });
}

TEST_CASE("policy ops: softmax cross-entropy over selected, weighted rows") {
    const int64_t rows = 5, V = 4;
    const std::vector<int64_t> targets = {1, -1, 3, 0, 2};
    const std::vector<float> weights = {1.0f, 9.0f, 0.5f, 2.0f, 0.0f};
    Vec logits = test::random_values(rows * V, 16, 2.0), dlogits, probs(rows * V);
    for (const float* w : {static_cast<const float*>(nullptr), weights.data()}) {
        CAPTURE(w != nullptr);
        auto forward = [&] {
            return Vec{cross_entropy_forward<double>(probs.data(), logits.data(), targets.data(), w, rows, V)};
        };
        // The loss by its definition, with plain arithmetic.
        double want = 0, total = 0;
        for (int64_t r = 0; r < rows; ++r) {
            if (targets[r] < 0) continue;
            double sum = 0;
            for (int64_t i = 0; i < V; ++i) sum += std::exp(logits[r * V + i]);
            const double wr = w ? w[r] : 1.0;
            want += wr * -std::log(std::exp(logits[r * V + targets[r]]) / sum);
            total += wr;
        }
        CHECK(forward()[0] == doctest::Approx(want / total).epsilon(1e-12));
        check_op("cross-entropy", {{"logits", &logits, &dlogits}}, forward, [&](const Vec& dout) {
            cross_entropy_backward<double>(dlogits.data(), probs.data(), targets.data(), w, rows, V, dout[0]);
        });
    }
    const std::vector<int64_t> none(rows, -1);
    CHECK(cross_entropy_forward<double>(probs.data(), logits.data(), none.data(), nullptr, rows, V) == 0.0);
}

TEST_CASE("policy ops: cross-entropy with soft targets over a row's choices beside hard ones") {
    // Row 1 has no hard target but a distribution over three choices; row 3 two choices whose
    // masses do not sum to 1 (the general formula); the others a hard target or nothing. A soft
    // row's softmax runs over its choices only.
    const int64_t rows = 4, V = 5;
    const std::vector<int64_t> targets = {2, -1, -1, -1};
    const std::vector<float> weights = {1.0f, 3.0f, 7.0f, 0.5f};
    const std::vector<int64_t> begin = {0, 0, 3, 3, 5}, tokens = {0, 4, 2, 1, 3};
    const std::vector<float> mass = {0.25f, 0.5f, 0.25f, 0.75f, 0.5f};
    const SoftTargets soft{begin.data(), tokens.data(), mass.data()};
    Vec logits = test::random_values(rows * V, 17, 2.0), dlogits, probs(rows * V);
    // log softmax of row r at token i, over `over` (every token when empty).
    auto log_p = [&](int64_t r, int64_t i, std::vector<int64_t> over) {
        if (over.empty())
            for (int64_t j = 0; j < V; ++j) over.push_back(j);
        double sum = 0;
        for (int64_t j : over) sum += std::exp(logits[r * V + j]);
        return logits[r * V + i] - std::log(sum);
    };
    const std::vector<int64_t> c1 = {0, 4, 2}, c3 = {1, 3};
    const double want = (1.0 * -log_p(0, 2, {}) +
                         3.0 * -(0.25 * log_p(1, 0, c1) + 0.5 * log_p(1, 4, c1) + 0.25 * log_p(1, 2, c1)) +
                         0.5 * -(0.75 * log_p(3, 1, c3) + 0.5 * log_p(3, 3, c3))) /
                        (1.0 + 3.0 + 0.5);
    auto forward = [&] {
        return Vec{cross_entropy_forward<double>(probs.data(), logits.data(), targets.data(), weights.data(), rows, V, 1, soft)};
    };
    CHECK(forward()[0] == doctest::Approx(want).epsilon(1e-12));
    CHECK(probs[1 * V + 1] == 0.0);  // not a choice of row 1
    CHECK(probs[1 * V + 0] + probs[1 * V + 4] + probs[1 * V + 2] == doctest::Approx(1.0));
    check_op("soft cross-entropy", {{"logits", &logits, &dlogits}}, forward, [&](const Vec& dout) {
        cross_entropy_backward<double>(dlogits.data(), probs.data(), targets.data(), weights.data(), rows, V, dout[0], 1, soft);
    });
}
