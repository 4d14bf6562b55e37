#include "src/model/engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include <Eigen/Core>
#include <cblas.h>
#include <immintrin.h>

#include "src/core/dot.h"
#include "src/core/error.h"
#include "src/core/gemm-bf16.h"
#include "src/core/provenance.h"
#include "src/core/threads.h"
#include "src/core/vec-math.h"
#include "src/model/norm.h"

namespace interp::model {

namespace {


// x[i, n) dotted with the rest of a row, converted first: the tail past the vector loops, or a
// whole row of a type without one (f32 copies, blocks dequantised).
float dot_tail(const uint8_t* row, DType dtype, const float* x, int64_t i, int64_t n) {
    if (i >= n) return 0;
    thread_local std::vector<float> tail;
    tail.resize(n - i);
    convert_to_f32(dtype, row + dtype_bytes(dtype, i), tail.data(), n - i);
    return dot_f32(tail.data(), x + i, n - i);
}

#if !defined(__AVX512F__) && defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
// 8 lanes: 8 bf16 or f16 weights as f32.
template <DType D>
__m256 load8(const uint8_t* p) {
    const __m128i h = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    if constexpr (D == DType::BF16) return _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_cvtepu16_epi32(h), 16));
    else return _mm256_cvtph_ps(h);
}

// `count` rows (1 to 4) dotted with one x, 16 weights a step into two accumulators per row, each
// x load serving every row. Decoding on a Zen 3 read about 18% faster four rows at a time than one
// (bench/openvla_step --profile decode): the x of a down_proj row (11008 floats) does not fit L1,
// and four rows read it a quarter as often. One row or four, a row's sum is made in the same
// order, so its bits do not depend on how many were dotted together.
template <DType D, int count>
void dot_rows_avx2(const uint8_t* row, size_t row_bytes, const float* x, int64_t n, float* out) {
    __m256 acc[count][2];
    for (auto& a : acc) a[0] = a[1] = _mm256_setzero_ps();
    int64_t i = 0;
    for (; i + 16 <= n; i += 16) {
        const __m256 x0 = _mm256_loadu_ps(x + i), x1 = _mm256_loadu_ps(x + i + 8);
        for (int r = 0; r < count; ++r) {
            const uint8_t* p = row + r * row_bytes + 2 * i;
            acc[r][0] = _mm256_fmadd_ps(load8<D>(p), x0, acc[r][0]);
            acc[r][1] = _mm256_fmadd_ps(load8<D>(p + 16), x1, acc[r][1]);
        }
    }
    for (int r = 0; r < count; ++r) {
        alignas(32) float lanes[8];
        _mm256_store_ps(lanes, _mm256_add_ps(acc[r][0], acc[r][1]));
        float s = 0;
        for (float v : lanes) s += v;
        out[r] = s + dot_tail(row + r * row_bytes, D, x, i, n);
    }
}
#endif

// A row of weights in their stored dtype dotted with f32 x, converting in registers: the decoding
// path reads each weight once, so this runs at the speed memory delivers the row.
float dot_row(const uint8_t* row, DType dtype, const float* x, int64_t n) {
#if defined(__AVX512F__)
    int64_t i = 0;
    float s = 0;
    if (dtype == DType::BF16 || dtype == DType::F16) {
        __m512 acc0 = _mm512_setzero_ps(), acc1 = _mm512_setzero_ps();
        auto load = [&](int64_t j) {
            const __m256i h = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + 2 * j));
            return dtype == DType::BF16 ? _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(h), 16))
                                        : _mm512_cvtph_ps(h);
        };
        for (; i + 32 <= n; i += 32) {
            // 8 KiB ahead into L2: the hardware prefetcher alone kept this loop at about 0.6 of the
            // read bandwidth here (bench/openvla_step's decoding, AMD Zen 4), this at about 0.85.
            // Rows lie end to end, so the address runs on into the next row; a prefetch never faults.
            _mm_prefetch(reinterpret_cast<const char*>(row + 2 * i) + 8192, _MM_HINT_T1);
            acc0 = _mm512_fmadd_ps(load(i), _mm512_loadu_ps(x + i), acc0);
            acc1 = _mm512_fmadd_ps(load(i + 16), _mm512_loadu_ps(x + i + 16), acc1);
        }
        s = _mm512_reduce_add_ps(_mm512_add_ps(acc0, acc1));
    }
    return s + dot_tail(row, dtype, x, i, n);
#elif defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
    // Without it a row was converted whole into a buffer and dotted after: two passes, decoding at
    // about half the read bandwidth on a Zen 3 (bench/engine).
    float s;
    if (dtype == DType::BF16) dot_rows_avx2<DType::BF16, 1>(row, 0, x, n, &s);
    else if (dtype == DType::F16) dot_rows_avx2<DType::F16, 1>(row, 0, x, n, &s);
    else s = dot_tail(row, dtype, x, 0, n);
    return s;
#else
    return dot_tail(row, dtype, x, 0, n);
#endif
}

// `count` consecutive rows from `row` on, each dotted with x into out[0, count) as dot_row does it,
// four at a time where there is code for that.
void dot_rows(const uint8_t* row, size_t row_bytes, DType dtype, const float* x, int64_t n, int64_t count, float* out) {
    int64_t r = 0;
#if !defined(__AVX512F__) && defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
    if (dtype == DType::BF16)
        for (; r + 4 <= count; r += 4) dot_rows_avx2<DType::BF16, 4>(row + r * row_bytes, row_bytes, x, n, out + r);
    else if (dtype == DType::F16)
        for (; r + 4 <= count; r += 4) dot_rows_avx2<DType::F16, 4>(row + r * row_bytes, row_bytes, x, n, out + r);
#endif
    for (; r < count; ++r) out[r] = dot_row(row + r * row_bytes, dtype, x, n);
}

std::vector<float> vector_of(const WeightView& w) {
    std::vector<float> v(w.numel());
    convert_to_f32(w.dtype, w.data, v.data(), v.size());
    return v;
}

}  // namespace

std::vector<double> rope_frequencies(const LlamaConfig& c, int64_t positions) {
    const RopeScaling& s = c.rope_scaling;
    const double dim = double(c.head_dim);
    double base = c.rope_theta;
    if (s.type == RopeScalingType::dynamic && positions > c.max_positions)
        base *= std::pow(s.factor * double(positions) / double(c.max_positions) - (s.factor - 1), dim / (dim - 2));
    std::vector<double> inv_freq(c.head_dim / 2);
    for (int64_t i = 0; i < c.head_dim / 2; ++i) {
        double f = 1.0 / std::pow(base, 2.0 * i / dim);
        if (s.type == RopeScalingType::linear) f /= s.factor;
        if (s.type == RopeScalingType::llama3) {
            // Wavelengths shorter than original / high_freq_factor stay, longer than original /
            // low_freq_factor are divided by factor, and the band between is interpolated.
            const double wavelength = 2 * M_PI / f, original = double(s.original_max_positions);
            if (wavelength > original / s.low_freq_factor) {
                f /= s.factor;
            } else if (wavelength >= original / s.high_freq_factor) {
                const double smooth = (original / wavelength - s.low_freq_factor) / (s.high_freq_factor - s.low_freq_factor);
                f = (1 - smooth) * f / s.factor + smooth * f;
            }
        }
        if (!c.rope_freq_factors.empty()) f /= c.rope_freq_factors[i];  // llama 3's scaling as a GGUF holds it
        inv_freq[i] = f;
    }
    return inv_freq;
}

namespace {

// The rotations of a call's T positions from p0 on: cos and sin of (p0 + t) * inv_freq[i] for
// each new position t and frequency i, [T, head_dim / 2] each, shared by every layer's queries
// and keys.
struct Rotations {
    std::vector<float> cos, sin;
    Rotations(int64_t T, int64_t p0, const std::vector<double>& inv_freq) {
        const int64_t half = static_cast<int64_t>(inv_freq.size());
        cos.resize(T * half);
        sin.resize(T * half);
        for (int64_t t = 0; t < T; ++t)
            for (int64_t i = 0; i < half; ++i) {
                const double angle = double(p0 + t) * inv_freq[i];
                cos[t * half + i] = static_cast<float>(std::cos(angle));
                sin[t * half + i] = static_cast<float>(std::sin(angle));
            }
    }
};

// Rotary embedding in place. transformers' rotate_half pairs dimension i with i + head_dim / 2;
// a GGUF checkpoint's q and k rows are permuted so that the pairs are adjacent, 2i and 2i + 1
// (model/gguf-model.h): the same rotation of the same values.
void rope(float* x, int64_t T, int64_t heads, int64_t hd, const Rotations& r, bool interleaved) {
    const int64_t half = hd / 2, step = interleaved ? 2 : 1, other = interleaved ? 1 : half;
    for (int64_t t = 0; t < T; ++t)
        for (int64_t h = 0; h < heads; ++h) {
            float* v = x + (t * heads + h) * hd;
            const float* c = r.cos.data() + t * half;
            const float* s = r.sin.data() + t * half;
            for (int64_t i = 0; i < half; ++i) {
                float& p = v[i * step];
                float& q = v[i * step + other];
                const float a = p, b = q;
                p = a * c[i] - b * s[i];
                q = b * c[i] + a * s[i];
            }
        }
}

// m = act(gate) * up, in place in gate: the activation the FFN hook acts on. Eigen's vectorised
// exp and tanh keep the activation from costing as much as a small model's matrix products.
void gated_activation(Activation act, float* gate, const float* up, int64_t n) {
    constexpr float kSqrtHalf = 0.70710678118654752f, kSqrtTwoOverPi = 0.79788456080286536f;
    Eigen::Map<Eigen::ArrayXf> g(gate, n);
    const Eigen::Map<const Eigen::ArrayXf> u(up, n);
    switch (act) {
        case Activation::silu: g = g / (1.0f + (-g).exp()) * u; break;
        case Activation::gelu:
            for (int64_t i = 0; i < n; ++i) gate[i] = 0.5f * gate[i] * (1.0f + std::erf(gate[i] * kSqrtHalf)) * up[i];
            break;
        case Activation::gelu_tanh: g = 0.5f * g * (1.0f + (kSqrtTwoOverPi * (g + 0.044715f * g.cube())).tanh()) * u; break;
        case Activation::relu: g = g.max(0.0f) * u; break;
    }
}

}  // namespace

// GCC 12's AVX-512 headers trip its own uninitialised-value warnings (_mm512_undefined_*).
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

constexpr int64_t kLinearSlice = 512;  // W rows per single-threaded sgemm (converted, non-f32 weights)
// New positions from which attention runs as matrix products. Shorter calls (the embedded policy's
// prompts of about 24 positions, decoding) keep the loop, and with it their results' bits.
constexpr int64_t kMatrixAttention = 64;

const char* activations_name(Activations a) { return a == Activations::bf16 ? "bf16" : "f32"; }

std::optional<Activations> activations_from_name(std::string_view s) {
    if (s == "f32") return Activations::f32;
    if (s == "bf16") return Activations::bf16;
    return std::nullopt;
}

void check_activations(Activations a, const Checkpoint& ck) {
    if (a != Activations::bf16) return;
    if (!gemm_bf16_available()) fail("--activations bf16: this CPU lacks AVX512-BF16 (use --activations f32)");
    if (ck.lm_head().dtype != DType::BF16)
        fail(ck.dir(), ": --activations bf16 multiplies BF16 weights, and these are ", dtype_name(ck.lm_head().dtype),
             " (use --activations f32)");
}

void linear(const WeightView& W, const float* x, int64_t T, float* y, int threads, Activations activations) {
    const int64_t out = W.rows(), in = W.cols();
    const bool direct = W.dtype == DType::F32 && reinterpret_cast<uintptr_t>(W.data) % 4 == 0;
    if (direct && T == 1) {  // one position over f32 weights: OpenBLAS's matrix-vector kernel
        openblas_set_num_threads(threads);
        cblas_sgemv(CblasRowMajor, CblasNoTrans, static_cast<int>(out), static_cast<int>(in), 1.0f,
                    reinterpret_cast<const float*>(W.data), static_cast<int>(in), x, 1, 0.0f, y, 1);
        return;
    }
    if (T <= 4) {  // decoding: every weight is read once, so the product runs at memory speed
        const size_t row_bytes = dtype_bytes(W.dtype, in);
        if (T == 1 && !direct) {
            parallel_for(out, 64, threads, [&](int64_t b, int64_t e) { dot_rows(W.data + b * row_bytes, row_bytes, W.dtype, x, in, e - b, y + b); });
            return;
        }
        parallel_for(out, 64, threads, [&](int64_t b, int64_t e) {
            for (int64_t o = b; o < e; ++o)
                for (int64_t t = 0; t < T; ++t)
                    y[t * out + o] = direct ? dot_f32(reinterpret_cast<const float*>(W.data) + o * in, x + t * in, in)
                                            : dot_row(W.data + o * row_bytes, W.dtype, x + t * in, in);
        });
        return;
    }
    if (activations == Activations::bf16 && W.dtype == DType::BF16 && gemm_bf16_available()) {
        // The rounded activations, kept by the calling thread between calls as the lanes' buffers below are.
        thread_local std::vector<uint16_t> kept16;
        std::vector<uint16_t>& x16 = kept16;
        x16.resize(static_cast<size_t>(T * in));
        parallel_for(T, 16, threads, [&](int64_t b, int64_t e) { convert_from_f32(DType::BF16, x + b * in, x16.data() + b * in, (e - b) * in); });
        gemm_bf16_abt(T, out, in, x16.data(), in, reinterpret_cast<const uint16_t*>(W.data), in, y, out, threads);
        return;
    }
    openblas_set_num_threads(threads);
    if (direct) {
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(T), static_cast<int>(out),
                    static_cast<int>(in), 1.0f, x, static_cast<int>(in), reinterpret_cast<const float*>(W.data),
                    static_cast<int>(in), 0.0f, y, static_cast<int>(out));
        return;
    }
    // Each lane (a thread) converts its own slices of W's rows into its own buffer and multiplies
    // them by single-threaded sgemm, so that conversion and products overlap across threads and no
    // thread waits on another (OpenBLAS's own threads spin while a conversion runs). The slices do
    // not depend on the thread count, and OpenBLAS sums each element along K alike in any slice:
    // the same bits on any number of threads. The lanes' buffers belong to the calling thread and
    // are kept between calls (a worker may be a thread of its own, when the pool is busy): fresh
    // pages would be faulted in on every call, which costs more than the product of a short prompt.
    openblas_set_num_threads(1);
    const int64_t slices = (out + kLinearSlice - 1) / kLinearSlice;
    const int lanes = static_cast<int>(std::min<int64_t>(std::max(1, threads), slices));
    thread_local std::vector<std::vector<float>> kept;
    std::vector<std::vector<float>>& buffers = kept;  // the caller's, named so the workers reach it
    if (buffers.size() < static_cast<size_t>(lanes)) buffers.resize(lanes);
    parallel_for(lanes, 1, lanes, [&](int64_t lane, int64_t) {
        std::vector<float>& w32 = buffers[lane];
        const size_t need = static_cast<size_t>(std::min(kLinearSlice, out) * in);
        if (w32.size() < need) w32.resize(need);
        for (int64_t s = lane; s < slices; s += lanes) {
            const int64_t b = s * kLinearSlice, n = std::min(kLinearSlice, out - b);
            convert_to_f32(W.dtype, W.data + dtype_bytes(W.dtype, b * in), w32.data(), n * in);
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(T), static_cast<int>(n), static_cast<int>(in), 1.0f, x,
                        static_cast<int>(in), w32.data(), static_cast<int>(in), 0.0f, y + b, static_cast<int>(out));
        }
    });
}

namespace {

// One forward call: the read-only model, the run's state, and the activations of its T new
// positions, with one method per layer operation.
struct Pass {
    const Checkpoint& ck;
    const LlamaConfig& c;
    EngineState& st;
    const int threads;
    const Activations activations;
    const int64_t T, p0;                         // new positions, and those already in the cache
    const int64_t qdim = c.n_heads * c.head_dim, kvdim = c.n_kv_heads * c.head_dim;
    const Rotations rotations{T, p0, rope_frequencies(c, p0 + T)};
    // The activations of the T new positions, carved from the state's scratch buffer.
    float *x, *h, *out, *q, *attn, *k, *v, *gate, *up;

    Pass(const Checkpoint& ck, EngineState& st, int threads, Activations activations, int64_t T)
        : ck(ck), c(ck.config()), st(st), threads(threads), activations(activations), T(T), p0(st.position) {
        const int64_t d = c.d_model, sizes[] = {d, d, d, qdim, qdim, kvdim, kvdim, c.d_ff, c.d_ff};
        float** parts[] = {&x, &h, &out, &q, &attn, &k, &v, &gate, &up};
        // Every part starts on a 64-byte boundary. Eigen's vectorised loops do an unaligned head
        // in scalar code (std::exp, not its packet exp, in the activation), so otherwise the
        // results would depend on where the heap put the buffer: they differed between threads.
        constexpr int64_t kAlign = 64 / sizeof(float);
        auto aligned = [](int64_t n) { return (n + kAlign - 1) / kAlign * kAlign; };
        int64_t total = kAlign;
        for (int64_t size : sizes) total += aligned(T * size);
        if (static_cast<int64_t>(st.scratch.size()) < total) st.scratch.resize(total);
        float* next = st.scratch.data();
        next += (kAlign - reinterpret_cast<uintptr_t>(next) / sizeof(float) % kAlign) % kAlign;
        for (int i = 0; i < 9; ++i) *parts[i] = std::exchange(next, next + aligned(T * sizes[i]));
    }

    void norm(const WeightView& weight, const float* in, int64_t rows, float* result) const {
        rms_norm(in, rows, c.d_model, vector_of(weight).data(), c.rms_norm_eps, result);
    }

    // y = in W^T (+ bias), for layer l's projection w.
    void project(int64_t l, LayerWeight w, const float* in, float* y) const {
        const WeightView& W = ck.layer(l, w);
        linear(W, in, T, y, threads, activations);
        if (const WeightView* bias = ck.layer_bias(l, w)) {
            const std::vector<float> b = vector_of(*bias);
            for (int64_t t = 0; t < T; ++t)
                for (int64_t o = 0; o < W.rows(); ++o) y[t * W.rows() + o] += b[o];
        }
    }

    void add_to_residual() {
        for (int64_t i = 0; i < T * c.d_model; ++i) x[i] += out[i];
    }

    // Self-attention of layer l: the new keys and values join the cache, every new query attends
    // to the positions up to its own.
    void attention(int64_t l) {
        const int64_t hd = c.head_dim, nh = c.n_heads, group = c.n_heads / c.n_kv_heads;
        norm(ck.layer(l, LayerWeight::attn_norm), x, T, h);
        project(l, LayerWeight::q_proj, h, q);
        project(l, LayerWeight::k_proj, h, k);
        project(l, LayerWeight::v_proj, h, v);
        rope(q, T, nh, hd, rotations, c.rope_interleaved);
        rope(k, T, c.n_kv_heads, hd, rotations, c.rope_interleaved);
        auto& keys = st.keys[l];
        auto& values = st.values[l];
        if (static_cast<int64_t>(keys.size()) < (p0 + T) * kvdim) {
            keys.resize((p0 + T) * kvdim);
            values.resize((p0 + T) * kvdim);
        }
        std::copy(k, k + T * kvdim, keys.begin() + p0 * kvdim);
        std::copy(v, v + T * kvdim, values.begin() + p0 * kvdim);
        const float scale = static_cast<float>(1.0 / std::sqrt(double(hd)));
        if (T >= kMatrixAttention) {
            // A long prompt (OpenVLA's 278 positions): per head, Q Kᵀ and P V as two single-threaded
            // sgemm with the causal softmax between, a head per task. Q Kᵀ runs over every cached
            // key and the masked half is set to zero: still several times faster than the
            // position-by-position loop below, which was 4.6% of OpenVLA's bf16 prefill.
            const int64_t L = p0 + T;
            openblas_set_num_threads(1);
            parallel_for(nh, 1, threads, [&](int64_t h0, int64_t h1) {
                thread_local std::vector<float> scores;
                scores.resize(T * L);
                for (int64_t head = h0; head < h1; ++head) {
                    const int64_t kvh = head / group;
                    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(T), static_cast<int>(L), static_cast<int>(hd),
                                scale, q + head * hd, static_cast<int>(nh * hd), keys.data() + kvh * hd, static_cast<int>(kvdim), 0.0f,
                                scores.data(), static_cast<int>(L));
                    for (int64_t t = 0; t < T; ++t) {
                        float* row = scores.data() + t * L;
                        const int64_t len = p0 + t + 1;
                        const double sum = exp_shifted(row, len, *std::max_element(row, row + len));
                        const float inv = static_cast<float>(1.0 / sum);
                        for (int64_t u = 0; u < len; ++u) row[u] *= inv;
                        std::fill(row + len, row + L, 0.0f);
                    }
                    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, static_cast<int>(T), static_cast<int>(hd), static_cast<int>(L),
                                1.0f, scores.data(), static_cast<int>(L), values.data() + kvh * hd, static_cast<int>(kvdim), 0.0f,
                                attn + head * hd, static_cast<int>(nh * hd));
                }
            });
        } else {
            parallel_for(T * nh, 1, threads, [&](int64_t b, int64_t e) {
                std::vector<float> scores(p0 + T);
                for (int64_t job = b; job < e; ++job) {
                    const int64_t t = job / nh, head = job % nh, kvh = head / group, len = p0 + t + 1;
                    const float* qv = q + (t * nh + head) * hd;
                    float m = -INFINITY;
                    for (int64_t s = 0; s < len; ++s) {
                        scores[s] = dot_f32(qv, keys.data() + s * kvdim + kvh * hd, hd) * scale;
                        m = std::max(m, scores[s]);
                    }
                    double sum = 0;
                    for (int64_t s = 0; s < len; ++s) sum += (scores[s] = std::exp(scores[s] - m));
                    float* o = attn + (t * nh + head) * hd;
                    std::fill(o, o + hd, 0.0f);
                    for (int64_t s = 0; s < len; ++s) {
                        const float p = static_cast<float>(scores[s] / sum);
                        const float* vv = values.data() + s * kvdim + kvh * hd;
                        for (int64_t i = 0; i < hd; ++i) o[i] += p * vv[i];
                    }
                }
            });
        }
        project(l, LayerWeight::o_proj, attn, out);
        add_to_residual();
    }

    // The hook on layer l's m = act(gate) * up, at every new position; records before acting.
    void hook(int64_t l) {
        const FfnHook& hook = st.hook;
        const int64_t f = c.d_ff;
        if (st.record_all) {
            std::vector<float>& all = st.activations[l];
            all.resize((p0 + T) * f);
            std::copy(gate, gate + T * f, all.begin() + p0 * f);
        }
        for (size_t n = 0; n < hook.neurons.size(); ++n) {
            if (hook.neurons[n].layer != l) continue;
            const int64_t i = hook.neurons[n].index;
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
    }

    // Gated FFN of layer l, with the hook at the input of down_proj.
    void feed_forward(int64_t l) {
        norm(ck.layer(l, LayerWeight::ffn_norm), x, T, h);
        project(l, LayerWeight::gate_proj, h, gate);
        project(l, LayerWeight::up_proj, h, up);
        gated_activation(c.activation, gate, up, T * c.d_ff);
        hook(l);
        project(l, LayerWeight::down_proj, gate, out);
        add_to_residual();
    }

    // Final norm and lm_head for the last `rows` positions.
    std::vector<float> logits(int64_t rows) {
        norm(ck.final_norm(), x + (T - rows) * c.d_model, rows, h);
        std::vector<float> result(rows * ck.lm_head().rows());
        linear(ck.lm_head(), h, rows, result.data(), threads, activations);
        return result;
    }
};

}  // namespace

Engine::Engine(const Checkpoint& ck, int threads, Activations activations)
    : ck_(ck), threads_(thread_count(threads)), activations_(activations) {
    if (!ck.forward_refusal().empty()) fail(ck.forward_refusal());
    check_activations(activations, ck);
    // f32: every product in f32 (OpenBLAS sgemm for prompts, row dot products when decoding);
    // bf16: prompts' products on the BF16 kernel.
    provenance_note_kernel("engine", cat(activations == Activations::bf16 ? "bf16 activations" : "f32", " (", dtype_name(ck.lm_head().dtype),
                                         " weights)"));
}

EngineState Engine::new_state() const {
    EngineState s;
    s.keys.resize(ck_.config().n_layers);
    s.values.resize(ck_.config().n_layers);
    return s;
}

std::vector<float> Engine::embed(const std::vector<int64_t>& ids) const {
    const WeightView& table = ck_.embed_tokens();
    std::vector<float> rows(ids.size() * ck_.config().d_model);
    for (size_t t = 0; t < ids.size(); ++t) {
        if (ids[t] < 0 || ids[t] >= table.rows())
            fail("forward: token id ", ids[t], " outside the vocabulary [0, ", table.rows(), ")");
        table.row_to_f32(ids[t], rows.data() + t * ck_.config().d_model);
    }
    return rows;
}

void Engine::check_call(const EngineState& st, int64_t T) const {
    const LlamaConfig& c = ck_.config();
    const int64_t end = st.position + T;
    if (T == 0) fail("forward: nothing to run (no positions)");
    // Dynamic NTK scaling exists to run past max_position_embeddings; the other kinds stop there.
    if (end > c.max_positions && c.rope_scaling.type != RopeScalingType::dynamic)
        fail("forward: ", end, " positions exceed max_position_embeddings = ", c.max_positions, " of ", ck_.dir());
    const FfnHook& hook = st.hook;
    if (hook.mode != HookMode::none && hook.alpha.size() != hook.neurons.size())
        fail("forward: the hook needs (unless mode none) one alpha per neuron");
    for (const NeuronId& n : hook.neurons)
        if (n.layer < 0 || n.layer >= c.n_layers || n.index < 0 || n.index >= c.d_ff)
            fail("forward: hook neuron ", n.layer, ":", n.index, " does not exist in ", ck_.dir(), " (", c.n_layers, " layers of ",
                 c.d_ff, " neurons)");
}

std::vector<float> Engine::forward_embeddings(EngineState& st, std::span<const float> embeddings, bool all_logits) const {
    const int64_t d = ck_.config().d_model, T = static_cast<int64_t>(embeddings.size()) / d;
    if (static_cast<int64_t>(embeddings.size()) != T * d)
        fail("forward: ", embeddings.size(), " input embedding values are not whole rows of d_model = ", d);
    check_call(st, T);
    Pass pass(ck_, st, threads_, activations_, T);
    std::copy(embeddings.begin(), embeddings.end(), pass.x);
    if (st.hook.record) st.recorded.assign(st.hook.neurons.size(), 0.0f);
    if (st.record_all) st.activations.resize(ck_.config().n_layers);
    for (int64_t l = 0; l < ck_.config().n_layers; ++l) {
        pass.attention(l);
        pass.feed_forward(l);
    }
    if (st.record_residual) st.residual.assign(pass.x, pass.x + T * d);
    st.position += T;
    return pass.logits(all_logits ? T : 1);
}

std::vector<float> Engine::forward(EngineState& st, const std::vector<int64_t>& ids, bool all_logits) const {
    return forward_embeddings(st, embed(ids), all_logits);
}

}  // namespace interp::model
