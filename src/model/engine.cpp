#include "model/engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <cblas.h>
#include <immintrin.h>

#include "core/error.h"
#include "core/dot.h"
#include "core/threads.h"

namespace interp {

namespace {


// A row of weights in their stored dtype dotted with f32 x, converting in registers: the decoding
// path reads each weight once, so this runs at the speed memory delivers the row.
float dot_row(const uint8_t* row, DType dtype, const float* x, int64_t n) {
    int64_t i = 0;
    float s = 0;
#if defined(__AVX512F__)
    if (dtype == DType::BF16 || dtype == DType::F16) {
        __m512 acc0 = _mm512_setzero_ps(), acc1 = _mm512_setzero_ps();
        auto load = [&](int64_t j) {
            const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + 2 * j));
            return dtype == DType::BF16 ? _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(h), 16))
                                        : _mm512_cvtph_ps(h);
        };
        for (; i + 32 <= n; i += 32) {
            acc0 = _mm512_fmadd_ps(load(i), _mm512_loadu_ps(x + i), acc0);
            acc1 = _mm512_fmadd_ps(load(i + 16), _mm512_loadu_ps(x + i + 16), acc1);
        }
        s = _mm512_reduce_add_ps(_mm512_add_ps(acc0, acc1));
    }
#endif
    if (i < n) {
        std::vector<float> tail(n - i);
        convert_to_f32(dtype, row + i * dtype_size(dtype), tail.data(), n - i);
        s += dot_f32(tail.data(), x + i, n - i);
    }
    return s;
}

// y = x / sqrt(mean(x^2) + eps) * w, row by row (Hugging Face's LlamaRMSNorm, in f32).
void rms_norm(const float* x, int64_t T, int64_t d, const std::vector<float>& w, double eps, float* y) {
    for (int64_t t = 0; t < T; ++t) {
        double ms = 0;
        for (int64_t i = 0; i < d; ++i) ms += double(x[t * d + i]) * x[t * d + i];
        const float scale = static_cast<float>(1.0 / std::sqrt(ms / d + eps));
        for (int64_t i = 0; i < d; ++i) y[t * d + i] = w[i] * (x[t * d + i] * scale);
    }
}

std::vector<float> vector_of(const WeightView& w) {
    std::vector<float> v(w.numel());
    convert_to_f32(w.dtype, w.data, v.data(), v.size());
    return v;
}

// Rotary embedding in place, rotate_half pairing: dimension i turns with i + head_dim / 2.
void rope(float* x, int64_t T, int64_t heads, int64_t hd, int64_t p0, const std::vector<float>& inv_freq) {
    const int64_t half = hd / 2;
    for (int64_t t = 0; t < T; ++t)
        for (int64_t i = 0; i < half; ++i) {
            const double angle = double(p0 + t) * inv_freq[i];
            const float c = static_cast<float>(std::cos(angle)), s = static_cast<float>(std::sin(angle));
            for (int64_t h = 0; h < heads; ++h) {
                float* v = x + (t * heads + h) * hd;
                const float a = v[i], b = v[i + half];
                v[i] = a * c - b * s;
                v[i + half] = b * c + a * s;
            }
        }
}

}  // namespace

// GCC 12's AVX-512 headers trip its own uninitialised-value warnings (_mm512_undefined_*).
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

void linear(const WeightView& W, const float* x, int64_t T, float* y, int threads) {
    const int64_t out = W.rows(), in = W.cols();
    const bool direct = W.dtype == DType::F32 && reinterpret_cast<uintptr_t>(W.data) % 4 == 0;
    if (T <= 4) {  // decoding: every weight is read once, so the product runs at memory speed
        const size_t row_bytes = in * dtype_size(W.dtype);
        parallel_for(out, 64, threads, [&](int64_t b, int64_t e) {
            for (int64_t o = b; o < e; ++o)
                for (int64_t t = 0; t < T; ++t)
                    y[t * out + o] = direct ? dot_f32(reinterpret_cast<const float*>(W.data) + o * in, x + t * in, in)
                                            : dot_row(W.data + o * row_bytes, W.dtype, x + t * in, in);
        });
        return;
    }
    openblas_set_num_threads(threads);
    if (direct) {
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(T), static_cast<int>(out),
                    static_cast<int>(in), 1.0f, x, static_cast<int>(in), reinterpret_cast<const float*>(W.data),
                    static_cast<int>(in), 0.0f, y, static_cast<int>(out));
        return;
    }
    // Rows converted per sgemm. The buffer is kept between calls: fresh pages would be faulted in
    // on every call, which costs more than the product of a short prompt.
    const int64_t block = 512;
    thread_local std::vector<float> w32;
    if (w32.size() < static_cast<size_t>(std::min(block, out) * in)) w32.resize(std::min(block, out) * in);
    float* buffer = w32.data();  // the calling thread's buffer, also for the workers below
    const size_t esize = dtype_size(W.dtype);
    for (int64_t b = 0; b < out; b += block) {
        const int64_t n = std::min(block, out - b);
        parallel_for(n, 64, threads, [&](int64_t r0, int64_t r1) {
            convert_to_f32(W.dtype, W.data + (b + r0) * in * esize, buffer + r0 * in, (r1 - r0) * in);
        });
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(T), static_cast<int>(n),
                    static_cast<int>(in), 1.0f, x, static_cast<int>(in), buffer, static_cast<int>(in), 0.0f, y + b,
                    static_cast<int>(out));
    }
}

Engine::Engine(const Checkpoint& ck, int threads) : ck_(ck), threads_(thread_count(threads)) {
    const LlamaConfig& c = ck.config();
    for (int64_t i = 0; i < c.head_dim / 2; ++i)
        inv_freq_.push_back(static_cast<float>(1.0 / std::pow(c.rope_theta, 2.0 * i / c.head_dim)));
}

EngineState Engine::new_state() const {
    EngineState s;
    s.keys.resize(ck_.config().n_layers);
    s.values.resize(ck_.config().n_layers);
    return s;
}

std::vector<float> Engine::forward(EngineState& st, const std::vector<int64_t>& ids, bool all_logits,
                                   const float* prefix, int64_t n_prefix) const {
    const LlamaConfig& c = ck_.config();
    const int64_t d = c.d_model, hd = c.head_dim, nh = c.n_heads, nkv = c.n_kv_heads, f = c.d_ff;
    const int64_t qdim = nh * hd, kvdim = nkv * hd, V = ck_.lm_head().rows();
    const int64_t T = static_cast<int64_t>(ids.size()) + n_prefix, p0 = st.position;
    if (T == 0) fail("forward: nothing to run (no ids)");
    if (n_prefix > 0 && ids.empty()) fail("forward: prefix embeddings go after a first id (BOS); give at least one id");
    if (p0 + T > c.max_positions)
        fail("forward: ", p0 + T, " positions exceed max_position_embeddings = ", c.max_positions, " of ", ck_.dir());
    for (int64_t id : ids)
        if (id < 0 || id >= ck_.embed_tokens().rows())
            fail("forward: token id ", id, " outside the vocabulary [0, ", ck_.embed_tokens().rows(), ")");
    const FfnHook& hook = st.hook;
    if (hook.layers.size() != hook.neurons.size() ||
        (hook.mode != HookMode::none && hook.alpha.size() != hook.neurons.size()))
        fail("forward: the hook needs one layer, one neuron and (unless mode none) one alpha per entry");
    for (size_t i = 0; i < hook.layers.size(); ++i)
        if (hook.layers[i] < 0 || hook.layers[i] >= c.n_layers || hook.neurons[i] < 0 || hook.neurons[i] >= f)
            fail("forward: hook neuron ", hook.layers[i], ":", hook.neurons[i], " does not exist in ", ck_.dir(), " (",
                 c.n_layers, " layers of ", f, " neurons)");

    // The input rows: the first id, the prefix vectors, the other ids.
    std::vector<float> x(T * d);
    for (int64_t t = 0, k = 0; t < T; ++t) {
        if (t >= 1 && t <= n_prefix) {
            std::copy(prefix + (t - 1) * d, prefix + t * d, x.begin() + t * d);
        } else {
            ck_.embed_tokens().row_to_f32(ids[k++], x.data() + t * d);
        }
    }

    std::vector<float> h(T * d), q(T * qdim), k(T * kvdim), v(T * kvdim), attn(T * qdim), o(T * d);
    std::vector<float> gate(T * f), up(T * f);
    if (hook.record) st.recorded.assign(hook.neurons.size(), 0.0f);
    for (int64_t l = 0; l < c.n_layers; ++l) {
        // Attention.
        rms_norm(x.data(), T, d, vector_of(ck_.layer(l, LayerWeight::attn_norm)), c.rms_norm_eps, h.data());
        linear(ck_.layer(l, LayerWeight::q_proj), h.data(), T, q.data(), threads_);
        linear(ck_.layer(l, LayerWeight::k_proj), h.data(), T, k.data(), threads_);
        linear(ck_.layer(l, LayerWeight::v_proj), h.data(), T, v.data(), threads_);
        rope(q.data(), T, nh, hd, p0, inv_freq_);
        rope(k.data(), T, nkv, hd, p0, inv_freq_);
        auto& keys = st.keys[l];
        auto& values = st.values[l];
        if (static_cast<int64_t>(keys.size()) < (p0 + T) * kvdim) {
            keys.resize((p0 + T) * kvdim);
            values.resize((p0 + T) * kvdim);
        }
        std::copy(k.begin(), k.end(), keys.begin() + p0 * kvdim);
        std::copy(v.begin(), v.end(), values.begin() + p0 * kvdim);
        const float scale = static_cast<float>(1.0 / std::sqrt(double(hd)));
        parallel_for(T * nh, 1, threads_, [&](int64_t b, int64_t e) {
            std::vector<float> scores(p0 + T);
            for (int64_t job = b; job < e; ++job) {
                const int64_t t = job / nh, head = job % nh, kvh = head / (nh / nkv), len = p0 + t + 1;
                const float* qv = q.data() + (t * nh + head) * hd;
                float m = -INFINITY;
                for (int64_t s = 0; s < len; ++s) {
                    scores[s] = dot_f32(qv, keys.data() + s * kvdim + kvh * hd, hd) * scale;
                    m = std::max(m, scores[s]);
                }
                double sum = 0;
                for (int64_t s = 0; s < len; ++s) sum += (scores[s] = std::exp(scores[s] - m));
                float* out = attn.data() + (t * nh + head) * hd;
                std::fill(out, out + hd, 0.0f);
                for (int64_t s = 0; s < len; ++s) {
                    const float p = static_cast<float>(scores[s] / sum);
                    const float* vv = values.data() + s * kvdim + kvh * hd;
                    for (int64_t i = 0; i < hd; ++i) out[i] += p * vv[i];
                }
            }
        });
        linear(ck_.layer(l, LayerWeight::o_proj), attn.data(), T, o.data(), threads_);
        for (int64_t i = 0; i < T * d; ++i) x[i] += o[i];

        // SwiGLU FFN, with the hook at the input of down_proj.
        rms_norm(x.data(), T, d, vector_of(ck_.layer(l, LayerWeight::ffn_norm)), c.rms_norm_eps, h.data());
        linear(ck_.layer(l, LayerWeight::gate_proj), h.data(), T, gate.data(), threads_);
        linear(ck_.layer(l, LayerWeight::up_proj), h.data(), T, up.data(), threads_);
        for (int64_t i = 0; i < T * f; ++i) gate[i] = gate[i] / (1.0f + std::exp(-gate[i])) * up[i];
        for (size_t n = 0; n < hook.neurons.size(); ++n) {
            if (hook.layers[n] != l) continue;
            const int64_t i = hook.neurons[n];
            if (hook.record) st.recorded[n] = gate[(T - 1) * f + i];
            for (int64_t t = 0; t < T; ++t) {
                float& m = gate[t * f + i];
                switch (hook.mode) {
                    case HookMode::replace: m = hook.alpha[n]; break;
                    case HookMode::add: m += hook.alpha[n]; break;
                    case HookMode::scale: m *= hook.alpha[n]; break;
                    case HookMode::none: break;
                }
            }
        }
        linear(ck_.layer(l, LayerWeight::down_proj), gate.data(), T, o.data(), threads_);
        for (int64_t i = 0; i < T * d; ++i) x[i] += o[i];
    }

    st.position += T;
    const int64_t first = all_logits ? 0 : T - 1, rows = T - first;
    rms_norm(x.data() + first * d, rows, d, vector_of(ck_.final_norm()), c.rms_norm_eps, h.data());
    std::vector<float> logits(rows * V);
    linear(ck_.lm_head(), h.data(), rows, logits.data(), threads_);
    return logits;
}

}  // namespace interp
