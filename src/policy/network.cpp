#include "src/policy/network.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "src/core/error.h"
#include "src/policy/ops.h"

namespace interp::policy {

namespace {

constexpr int64_t kLayerTensors = 9;  // per layer, in LayerWeight order (model/checkpoint.h)

}  // namespace

std::vector<TensorEntry> network_layout(const NetworkConfig& c) {
    const int64_t d = c.d_model, qdim = c.n_heads * c.head_dim(), kvdim = c.n_kv_heads * c.head_dim();
    std::vector<TensorEntry> t;
    auto add = [&](std::string name, std::vector<int64_t> shape) {
        TensorEntry e;
        e.name = std::move(name);
        e.shape = std::move(shape);
        e.numel = 1;
        for (int64_t n : e.shape) e.numel *= n;
        e.offset = t.empty() ? 0 : t.back().offset + t.back().numel;
        e.matrix = e.shape.size() == 2;
        t.push_back(std::move(e));
    };
    add("model.embed_tokens.weight", {c.vocab, d});
    for (int64_t l = 0; l < c.n_layers; ++l) {
        const std::string base = cat("model.layers.", l, ".");
        add(base + "input_layernorm.weight", {d});
        add(base + "self_attn.q_proj.weight", {qdim, d});
        add(base + "self_attn.k_proj.weight", {kvdim, d});
        add(base + "self_attn.v_proj.weight", {kvdim, d});
        add(base + "self_attn.o_proj.weight", {d, qdim});
        add(base + "post_attention_layernorm.weight", {d});
        add(base + "mlp.gate_proj.weight", {c.d_ff, d});
        add(base + "mlp.up_proj.weight", {c.d_ff, d});
        add(base + "mlp.down_proj.weight", {d, c.d_ff});
    }
    add("model.norm.weight", {d});
    add("lm_head.weight", {c.vocab, d});
    if (c.n_prefix > 0) {
        add("projector.fc1.weight", {c.projector_hidden, c.obs_dim});
        add("projector.fc1.bias", {c.projector_hidden});
        add("projector.fc2.weight", {d, c.projector_hidden});
        add("projector.fc2.bias", {d});
    }
    return t;
}

namespace {

// A batch's soft targets are whole compressed rows over its positions, with distinct tokens in the
// vocabulary, finite non-negative masses, and no hard target on the same position.
void check_soft_targets(const Batch& batch, int64_t rows, int64_t vocab) {
    if (batch.soft_begin.empty()) {
        if (!batch.soft_tokens.empty() || !batch.soft_mass.empty())
            fail("policy batch: soft targets without soft_begin");
        return;
    }
    const auto& begin = batch.soft_begin;
    if (static_cast<int64_t>(begin.size()) != rows + 1 || begin[0] != 0 ||
        begin[rows] != static_cast<int64_t>(batch.soft_tokens.size()) || batch.soft_tokens.size() != batch.soft_mass.size())
        fail("policy batch: soft_begin needs ", rows + 1, " entries from 0 to the ", batch.soft_tokens.size(),
             " soft tokens (and as many masses)");
    for (int64_t r = 0; r < rows; ++r) {
        if (begin[r + 1] < begin[r]) fail("policy batch: soft_begin decreases at position ", r);
        for (int64_t i = begin[r]; i < begin[r + 1]; ++i)
            for (int64_t j = begin[r]; j < i; ++j)
                if (batch.soft_tokens[i] == batch.soft_tokens[j])
                    fail("policy batch: position ", r, " lists soft target token ", batch.soft_tokens[i], " twice");
        if (begin[r + 1] > begin[r] && batch.targets[r] != -1)
            fail("policy batch: position ", r, " has both a target and soft targets");
    }
    for (size_t j = 0; j < batch.soft_tokens.size(); ++j) {
        if (batch.soft_tokens[j] < 0 || batch.soft_tokens[j] >= vocab)
            fail("policy batch: soft target token ", batch.soft_tokens[j], " outside [0, ", vocab, ")");
        if (!(batch.soft_mass[j] >= 0) || !std::isfinite(batch.soft_mass[j]))
            fail("policy batch: soft target mass ", batch.soft_mass[j], " (must be finite and >= 0)");
    }
}

// Pointers to every tensor of one flat buffer (the parameters or the gradients).
template <typename P>
struct Tensors {
    P *embed, *final_norm, *lm_head;
    struct Layer {
        P *attn_norm, *q_proj, *k_proj, *v_proj, *o_proj, *ffn_norm, *gate_proj, *up_proj, *down_proj;
    };
    std::vector<Layer> layers;
    P *fc1_w = nullptr, *fc1_b = nullptr, *fc2_w = nullptr, *fc2_b = nullptr;
};

template <typename P>
Tensors<P> tensors_in(P* base, const std::vector<TensorEntry>& t, const NetworkConfig& c) {
    auto at = [&](int64_t i) { return base + t[i].offset; };
    Tensors<P> v;
    v.embed = at(0);
    for (int64_t l = 0; l < c.n_layers; ++l) {
        const int64_t i = 1 + l * kLayerTensors;
        v.layers.push_back(
            {at(i), at(i + 1), at(i + 2), at(i + 3), at(i + 4), at(i + 5), at(i + 6), at(i + 7), at(i + 8)});
    }
    const int64_t tail = 1 + c.n_layers * kLayerTensors;
    v.final_norm = at(tail);
    v.lm_head = at(tail + 1);
    if (c.n_prefix > 0) {
        v.fc1_w = at(tail + 2);
        v.fc1_b = at(tail + 3);
        v.fc2_w = at(tail + 4);
        v.fc2_b = at(tail + 5);
    }
    return v;
}

template <typename T>
void zero(std::vector<T>& v) {
    std::fill(v.begin(), v.end(), T(0));
}

// Linear-GELU-Linear on n observation rows (already in T); keeps the hidden layer before and after GELU.
template <typename T>
void projector_forward(const Tensors<const T>& W, const NetworkConfig& c, const T* obs, int64_t n, T* pre, T* hidden,
                       T* out, int threads) {
    linear_forward<T>(pre, obs, W.fc1_w, W.fc1_b, n, c.obs_dim, c.projector_hidden, threads);
    gelu_forward<T>(hidden, pre, n * c.projector_hidden);
    linear_forward<T>(out, hidden, W.fc2_w, W.fc2_b, n, c.projector_hidden, c.d_model, threads);
}

// Normal deviates from a generator whose sequence the C++ standard fixes (Box-Muller on
// mt19937_64), unlike std::normal_distribution, whose algorithm is the library's choice.
class Normal {
public:
    explicit Normal(uint64_t seed) : gen_(seed) {}
    double next() {
        const double u1 = (static_cast<double>(gen_() >> 11) + 1.0) * 0x1p-53;  // (0, 1]
        const double u2 = static_cast<double>(gen_() >> 11) * 0x1p-53;
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
    }

private:
    std::mt19937_64 gen_;
};

}  // namespace

void network_config_check(const NetworkConfig& c) {
    auto positive = [](int64_t v, const char* what) {
        if (v <= 0) fail("policy network: ", what, " must be positive, not ", v);
    };
    positive(c.vocab, "vocab");
    positive(c.d_model, "d_model");
    positive(c.n_layers, "n_layers");
    positive(c.n_heads, "n_heads");
    positive(c.n_kv_heads, "n_kv_heads");
    positive(c.d_ff, "d_ff");
    positive(c.max_positions, "max_positions");
    if (c.d_model % c.n_heads != 0)
        fail("policy network: d_model ", c.d_model, " is not a multiple of n_heads ", c.n_heads);
    if (c.head_dim() % 2 != 0) fail("policy network: head dimension ", c.head_dim(), " must be even (rotary pairs)");
    if (c.n_heads % c.n_kv_heads != 0)
        fail("policy network: n_heads ", c.n_heads, " is not a multiple of n_kv_heads ", c.n_kv_heads);
    if (!(c.rms_norm_eps > 0) || !(c.rope_theta > 0))
        fail("policy network: rms_norm_eps and rope_theta must be positive");
    if (c.n_prefix < 0) fail("policy network: n_prefix must not be negative, not ", c.n_prefix);
    if (c.n_prefix > 0) {
        positive(c.obs_dim, "obs_dim (with a prefix)");
        positive(c.projector_hidden, "projector_hidden (with a prefix)");
    } else if (c.obs_dim != 0 || c.projector_hidden != 0) {
        fail("policy network: obs_dim and projector_hidden are set but n_prefix is 0 (no projector)");
    }
    // Bounds far above any policy network, so that no product of sizes overflows and no table
    // sized by config.json alone (rotary tables: max_positions) asks for more memory than exists.
    for (int64_t v : {c.vocab, c.d_model, c.d_ff, c.obs_dim, c.projector_hidden})
        if (v > (int64_t(1) << 24)) fail("policy network: a size of ", v, " is more than 16777216");
    if (c.n_layers > 1024 || c.max_positions > (int64_t(1) << 20) || c.n_prefix > (int64_t(1) << 20))
        fail("policy network: n_layers above 1024, or max_positions or n_prefix above 1048576");
    if (c.max_positions < c.n_prefix + 2)
        fail("policy network: max_positions ", c.max_positions, " leaves no room after BOS and ", c.n_prefix,
             " prefix slots");
}

template <typename T>
struct Network<T>::Activations {
    struct Layer {
        std::vector<T> x, rstd1, h1, q, k, v, att, ao, x_mid, rstd2, h2, gate, up, m;
    };
    int64_t B = 0, T_ = 0;
    std::vector<int64_t> ids, targets;
    std::vector<float> weights;
    std::vector<int64_t> soft_begin, soft_tokens;
    std::vector<float> soft_mass;
    SoftTargets soft() const {
        if (soft_begin.empty()) return {};
        return {soft_begin.data(), soft_tokens.data(), soft_mass.data()};
    }
    std::vector<T> obs, pre1, hidden1, prefix;  // projector: inputs, fc1 out, GELU out, embeddings
    std::vector<Layer> layers;
    std::vector<T> x_final, rstd_final, h_final, probs;
    // Scratch of forward and backward, kept between calls (fresh pages cost more than small products).
    std::vector<T> q_lin, k_lin, proj_out;
    std::vector<T> dlogits, dh, dres, dxmid, dtmp, dm, dgate, dup, dao, dq, dk, dv, dq_lin, dk_lin;
    std::vector<T> dprefix, dhidden1, dpre1;

    void resize(const NetworkConfig& c, int64_t B_, int64_t T__) {
        B = B_;
        T_ = T__;
        const int64_t rows = B * T_, d = c.d_model, f = c.d_ff, hd = c.head_dim();
        const int64_t qdim = c.n_heads * hd, kvdim = c.n_kv_heads * hd, np = B * c.n_prefix;
        layers.resize(c.n_layers);
        for (auto& L : layers) {
            for (auto* v : {&L.x, &L.h1, &L.x_mid, &L.h2}) v->resize(rows * d);
            for (auto* v : {&L.rstd1, &L.rstd2}) v->resize(rows);
            for (auto* v : {&L.q, &L.ao}) v->resize(rows * qdim);
            for (auto* v : {&L.k, &L.v}) v->resize(rows * kvdim);
            for (auto* v : {&L.gate, &L.up, &L.m}) v->resize(rows * f);
            L.att.resize(B * c.n_heads * T_ * T_);
        }
        for (auto* v : {&x_final, &h_final, &proj_out, &dh, &dres, &dxmid, &dtmp}) v->resize(rows * d);
        rstd_final.resize(rows);
        for (auto* v : {&probs, &dlogits}) v->resize(rows * c.vocab);
        for (auto* v : {&q_lin, &dao, &dq, &dq_lin}) v->resize(rows * qdim);
        for (auto* v : {&k_lin, &dk, &dv, &dk_lin}) v->resize(rows * kvdim);
        for (auto* v : {&dm, &dgate, &dup}) v->resize(rows * f);
        obs.resize(np * c.obs_dim);
        for (auto* v : {&pre1, &hidden1, &dhidden1, &dpre1}) v->resize(np * c.projector_hidden);
        for (auto* v : {&prefix, &dprefix}) v->resize(np * d);
    }
};

template <typename T>
void Network<T>::ActivationsDeleter::operator()(Activations* a) const {
    delete a;
}

template <typename T>
Network<T>::Network(const NetworkConfig& config) : config_(config), acts_(new Activations) {
    network_config_check(config_);
    tensors_ = network_layout(config_);
    const int64_t n = tensors_.back().offset + tensors_.back().numel;
    params_.assign(n, T(0));
    grads_.assign(n, T(0));
    const int64_t half = config_.head_dim() / 2;
    rope_cos_.resize(config_.max_positions * half);
    rope_sin_.resize(config_.max_positions * half);
    rope_tables<T>(rope_cos_.data(), rope_sin_.data(), config_.max_positions, config_.head_dim(), config_.rope_theta);
}

template <typename T>
void Network<T>::init(uint64_t seed, double embedding_std) {
    Normal normal(seed);
    const double residual_scale = 1.0 / std::sqrt(2.0 * config_.n_layers);
    for (const auto& t : tensors_) {
        T* p = params_.data() + t.offset;
        const bool norm = t.name.find("norm.weight") != std::string::npos, bias = t.name.ends_with(".bias");
        double std = 0.02;
        if (t.name.ends_with("o_proj.weight") || t.name.ends_with("down_proj.weight")) std *= residual_scale;
        if (t.name == "projector.fc1.weight") std = 1.0 / std::sqrt(double(config_.obs_dim));
        if (t.name == "model.embed_tokens.weight") std = embedding_std;
        for (int64_t i = 0; i < t.numel; ++i) p[i] = norm ? T(1) : bias ? T(0) : static_cast<T>(std * normal.next());
    }
}

template <typename T>
const TensorEntry& Network<T>::tensor(const std::string& name) const {
    for (const auto& t : tensors_)
        if (t.name == name) return t;
    fail("policy network: no tensor '", name, "'");
}

template <typename T>
void Network<T>::zero_gradients() {
    zero(grads_);
}

template <typename T>
std::vector<T> Network<T>::project(const float* observations, int64_t n) const {
    if (config_.n_prefix == 0) fail("policy network: project: the network has no projector (n_prefix 0)");
    const auto W = tensors_in<const T>(params_.data(), tensors_, config_);
    std::vector<T> obs(observations, observations + n * config_.obs_dim);
    std::vector<T> pre(n * config_.projector_hidden), hidden(pre.size()), out(n * config_.d_model);
    projector_forward<T>(W, config_, obs.data(), n, pre.data(), hidden.data(), out.data(), 1);
    return out;
}

template <typename T>
double Network<T>::forward(const Batch& batch, int threads) {
    const NetworkConfig& c = config_;
    const int64_t B = batch.size, T_ = batch.length, rows = B * T_, P = c.n_prefix;
    if (B <= 0 || T_ <= 0) fail("policy batch: size ", B, " x length ", T_, " is empty");
    if (T_ > c.max_positions) fail("policy batch: length ", T_, " exceeds max_positions ", c.max_positions);
    if (T_ < P + 1) fail("policy batch: length ", T_, " has no room for BOS and ", P, " prefix slots");
    if (static_cast<int64_t>(batch.tokens.size()) != rows || static_cast<int64_t>(batch.targets.size()) != rows)
        fail("policy batch: tokens and targets need ", rows, " entries (", B, " x ", T_, "), not ", batch.tokens.size(),
             " and ", batch.targets.size());
    if (!batch.weights.empty() && static_cast<int64_t>(batch.weights.size()) != rows)
        fail("policy batch: weights need ", rows, " entries or none, not ", batch.weights.size());
    if (static_cast<int64_t>(batch.observations.size()) != B * P * c.obs_dim)
        fail("policy batch: observations need ", B * P * c.obs_dim, " values (", B, " x ", P, " x ", c.obs_dim,
             "), not ", batch.observations.size());
    for (float w : batch.weights)
        if (!(w >= 0) || !std::isfinite(w)) fail("policy batch: loss weight ", w, " (weights must be finite and >= 0)");
    check_soft_targets(batch, rows, c.vocab);
    for (int64_t r = 0; r < rows; ++r) {
        const int64_t t = r % T_, id = batch.tokens[r], target = batch.targets[r];
        const bool slot = t >= 1 && t <= P;
        if (slot ? id != -1 : (id < 0 || id >= c.vocab))
            fail("policy batch: sequence ", r / T_, " position ", t, ": token ", id,
                 slot ? " in a prefix slot (must be -1)" : cat(" outside the vocabulary [0, ", c.vocab, ")"));
        if (target < -1 || target >= c.vocab)
            fail("policy batch: sequence ", r / T_, " position ", t, ": target ", target, " outside [-1, ", c.vocab,
                 ")");
    }

    Activations& a = *acts_;
    a.resize(c, B, T_);
    a.ids = batch.tokens;
    a.targets = batch.targets;
    a.weights = batch.weights;
    a.soft_begin = batch.soft_begin;
    a.soft_tokens = batch.soft_tokens;
    a.soft_mass = batch.soft_mass;
    const auto W = tensors_in<const T>(params_.data(), tensors_, c);
    const int64_t d = c.d_model, f = c.d_ff, hd = c.head_dim();
    const int64_t qdim = c.n_heads * hd, kvdim = c.n_kv_heads * hd;
    const AttentionShape shape{B, T_, c.n_heads, c.n_kv_heads, hd};

    T* x = a.layers[0].x.data();
    embedding_forward<T>(x, a.ids.data(), W.embed, rows, d);
    if (P > 0) {
        std::copy(batch.observations.begin(), batch.observations.end(), a.obs.begin());
        projector_forward<T>(W, c, a.obs.data(), B * P, a.pre1.data(), a.hidden1.data(), a.prefix.data(), threads);
        for (int64_t b = 0; b < B; ++b)
            std::copy(a.prefix.begin() + b * P * d, a.prefix.begin() + (b + 1) * P * d, x + (b * T_ + 1) * d);
    }
    for (int64_t l = 0; l < c.n_layers; ++l) {
        auto& L = a.layers[l];
        const auto& w = W.layers[l];
        T* next = l + 1 < c.n_layers ? a.layers[l + 1].x.data() : a.x_final.data();
        rmsnorm_forward<T>(L.h1.data(), L.rstd1.data(), L.x.data(), w.attn_norm, rows, d, c.rms_norm_eps);
        linear_forward<T>(a.q_lin.data(), L.h1.data(), w.q_proj, nullptr, rows, d, qdim, threads);
        linear_forward<T>(a.k_lin.data(), L.h1.data(), w.k_proj, nullptr, rows, d, kvdim, threads);
        linear_forward<T>(L.v.data(), L.h1.data(), w.v_proj, nullptr, rows, d, kvdim, threads);
        rope_forward<T>(L.q.data(), a.q_lin.data(), rope_cos_.data(), rope_sin_.data(), B, T_, c.n_heads, hd);
        rope_forward<T>(L.k.data(), a.k_lin.data(), rope_cos_.data(), rope_sin_.data(), B, T_, c.n_kv_heads, hd);
        attention_forward<T>(L.ao.data(), L.att.data(), L.q.data(), L.k.data(), L.v.data(), shape, threads);
        linear_forward<T>(a.proj_out.data(), L.ao.data(), w.o_proj, nullptr, rows, qdim, d, threads);
        residual_forward<T>(L.x_mid.data(), L.x.data(), a.proj_out.data(), rows * d);
        rmsnorm_forward<T>(L.h2.data(), L.rstd2.data(), L.x_mid.data(), w.ffn_norm, rows, d, c.rms_norm_eps);
        linear_forward<T>(L.gate.data(), L.h2.data(), w.gate_proj, nullptr, rows, d, f, threads);
        linear_forward<T>(L.up.data(), L.h2.data(), w.up_proj, nullptr, rows, d, f, threads);
        swiglu_forward<T>(L.m.data(), L.gate.data(), L.up.data(), rows * f, threads);
        linear_forward<T>(a.proj_out.data(), L.m.data(), w.down_proj, nullptr, rows, f, d, threads);
        residual_forward<T>(next, L.x_mid.data(), a.proj_out.data(), rows * d);
    }
    rmsnorm_forward<T>(a.h_final.data(), a.rstd_final.data(), a.x_final.data(), W.final_norm, rows, d, c.rms_norm_eps);
    logits_.resize(rows * c.vocab);
    linear_forward<T>(logits_.data(), a.h_final.data(), W.lm_head, nullptr, rows, d, c.vocab, threads);
    return cross_entropy_forward<T>(a.probs.data(), logits_.data(), a.targets.data(),
                                    a.weights.empty() ? nullptr : a.weights.data(), rows, c.vocab, threads, a.soft());
}

template <typename T>
void Network<T>::backward(int threads, double dloss) {
    const NetworkConfig& c = config_;
    Activations& a = *acts_;
    if (a.B == 0) fail("policy network: backward before forward");
    const int64_t B = a.B, T_ = a.T_, rows = B * T_, P = c.n_prefix;
    const int64_t d = c.d_model, f = c.d_ff, hd = c.head_dim(), qdim = c.n_heads * hd, kvdim = c.n_kv_heads * hd;
    const AttentionShape shape{B, T_, c.n_heads, c.n_kv_heads, hd};
    const auto W = tensors_in<const T>(params_.data(), tensors_, c);
    const auto G = tensors_in<T>(grads_.data(), tensors_, c);

    zero(a.dlogits);
    cross_entropy_backward<T>(a.dlogits.data(), a.probs.data(), a.targets.data(),
                              a.weights.empty() ? nullptr : a.weights.data(), rows, c.vocab, dloss, threads, a.soft());
    zero(a.dh);
    linear_backward<T>(a.dh.data(), G.lm_head, nullptr, a.dlogits.data(), a.h_final.data(), W.lm_head, rows, d, c.vocab,
                       threads);
    zero(a.dres);  // from here on: d(loss)/d(the residual stream) at the current layer's output
    rmsnorm_backward<T>(a.dres.data(), G.final_norm, a.dh.data(), a.x_final.data(), W.final_norm, a.rstd_final.data(),
                        rows, d);
    for (int64_t l = c.n_layers - 1; l >= 0; --l) {
        const auto& L = a.layers[l];
        const auto& w = W.layers[l];
        const auto& g = G.layers[l];
        // FFN half: x_out = x_mid + down(swiglu(gate(h2), up(h2))), h2 = rmsnorm(x_mid).
        zero(a.dxmid);
        zero(a.dtmp);
        residual_backward<T>(a.dxmid.data(), a.dtmp.data(), a.dres.data(), rows * d);
        zero(a.dm);
        linear_backward<T>(a.dm.data(), g.down_proj, nullptr, a.dtmp.data(), L.m.data(), w.down_proj, rows, f, d,
                           threads);
        zero(a.dgate);
        zero(a.dup);
        swiglu_backward<T>(a.dgate.data(), a.dup.data(), a.dm.data(), L.gate.data(), L.up.data(), rows * f, threads);
        zero(a.dh);
        linear_backward<T>(a.dh.data(), g.gate_proj, nullptr, a.dgate.data(), L.h2.data(), w.gate_proj, rows, d, f,
                           threads);
        linear_backward<T>(a.dh.data(), g.up_proj, nullptr, a.dup.data(), L.h2.data(), w.up_proj, rows, d, f, threads);
        rmsnorm_backward<T>(a.dxmid.data(), g.ffn_norm, a.dh.data(), L.x_mid.data(), w.ffn_norm, L.rstd2.data(), rows,
                            d);
        // Attention half: x_mid = x + o(attention(rope(q(h1)), rope(k(h1)), v(h1))), h1 = rmsnorm(x).
        zero(a.dres);
        zero(a.dtmp);
        residual_backward<T>(a.dres.data(), a.dtmp.data(), a.dxmid.data(), rows * d);
        zero(a.dao);
        linear_backward<T>(a.dao.data(), g.o_proj, nullptr, a.dtmp.data(), L.ao.data(), w.o_proj, rows, qdim, d,
                           threads);
        zero(a.dq);
        zero(a.dk);
        zero(a.dv);
        attention_backward<T>(a.dq.data(), a.dk.data(), a.dv.data(), a.dao.data(), L.att.data(), L.q.data(), L.k.data(),
                              L.v.data(), shape, threads);
        zero(a.dq_lin);
        zero(a.dk_lin);
        rope_backward<T>(a.dq_lin.data(), a.dq.data(), rope_cos_.data(), rope_sin_.data(), B, T_, c.n_heads, hd);
        rope_backward<T>(a.dk_lin.data(), a.dk.data(), rope_cos_.data(), rope_sin_.data(), B, T_, c.n_kv_heads, hd);
        zero(a.dh);
        linear_backward<T>(a.dh.data(), g.q_proj, nullptr, a.dq_lin.data(), L.h1.data(), w.q_proj, rows, d, qdim,
                           threads);
        linear_backward<T>(a.dh.data(), g.k_proj, nullptr, a.dk_lin.data(), L.h1.data(), w.k_proj, rows, d, kvdim,
                           threads);
        linear_backward<T>(a.dh.data(), g.v_proj, nullptr, a.dv.data(), L.h1.data(), w.v_proj, rows, d, kvdim, threads);
        rmsnorm_backward<T>(a.dres.data(), g.attn_norm, a.dh.data(), L.x.data(), w.attn_norm, L.rstd1.data(), rows, d);
    }
    // The input rows: token embeddings, and the prefix slots back through the projector.
    embedding_backward<T>(G.embed, a.dres.data(), a.ids.data(), rows, d);
    if (P > 0) {
        for (int64_t b = 0; b < B; ++b)
            std::copy(a.dres.begin() + (b * T_ + 1) * d, a.dres.begin() + (b * T_ + 1 + P) * d,
                      a.dprefix.begin() + b * P * d);
        zero(a.dhidden1);
        linear_backward<T>(a.dhidden1.data(), G.fc2_w, G.fc2_b, a.dprefix.data(), a.hidden1.data(), W.fc2_w, B * P,
                           c.projector_hidden, d, threads);
        zero(a.dpre1);
        gelu_backward<T>(a.dpre1.data(), a.dhidden1.data(), a.pre1.data(), B * P * c.projector_hidden);
        linear_backward<T>(nullptr, G.fc1_w, G.fc1_b, a.dpre1.data(), a.obs.data(), W.fc1_w, B * P, c.obs_dim,
                           c.projector_hidden, threads);
    }
}

template class Network<float>;
template class Network<double>;

}  // namespace interp::policy
