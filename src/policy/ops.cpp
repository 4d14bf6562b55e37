#include "src/policy/ops.h"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

#include <cblas.h>

#include "src/core/threads.h"

namespace interp::policy {

namespace {

// One BLAS call, on the calling thread (OpenBLAS is held to one thread by the callers).
template <typename T>
void blas_gemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda,
               const T* B, int64_t ldb, T beta, T* C, int64_t ldc) {
    const auto ta = trans_a ? CblasTrans : CblasNoTrans, tb = trans_b ? CblasTrans : CblasNoTrans;
    const int m = static_cast<int>(M), n = static_cast<int>(N), k = static_cast<int>(K);
    if constexpr (std::is_same_v<T, float>)
        cblas_sgemm(CblasRowMajor, ta, tb, m, n, k, alpha, A, static_cast<int>(lda), B, static_cast<int>(ldb), beta, C,
                    static_cast<int>(ldc));
    else
        cblas_dgemm(CblasRowMajor, ta, tb, m, n, k, alpha, A, static_cast<int>(lda), B, static_cast<int>(ldb), beta, C,
                    static_cast<int>(ldc));
}

// Rows of C per BLAS call. OpenBLAS's own threading changes its results with the thread count
// (measured: 1, 2, 3 and 4 threads give three different answers at every shape the network uses),
// so the products are cut here into blocks that do not depend on it, each one single-threaded call.
constexpr int64_t kGemmRows = 64;

// Work per thread hand-out for element-wise loops and softmax rows: enough to outweigh the hand-out.
constexpr int64_t kElementBlock = 1 << 14, kSoftmaxRows = 16;

}  // namespace

template <typename T>
void gemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
          int64_t ldb, T beta, T* C, int64_t ldc, int threads) {
    if (M == 0 || N == 0) return;
    openblas_set_num_threads(1);
    parallel_for(M, kGemmRows, threads, [&](int64_t begin, int64_t end) {
        const T* a = trans_a ? A + begin : A + begin * lda;
        blas_gemm<T>(trans_a, trans_b, end - begin, N, K, alpha, a, lda, B, ldb, beta, C + begin * ldc, ldc);
    });
}

template <typename T>
void embedding_forward(T* out, const int64_t* ids, const T* table, int64_t rows, int64_t d) {
    for (int64_t r = 0; r < rows; ++r)
        if (ids[r] >= 0) std::copy(table + ids[r] * d, table + (ids[r] + 1) * d, out + r * d);
}

template <typename T>
void embedding_backward(T* dtable, const T* dout, const int64_t* ids, int64_t rows, int64_t d) {
    for (int64_t r = 0; r < rows; ++r) {
        if (ids[r] < 0) continue;
        T* row = dtable + ids[r] * d;
        for (int64_t i = 0; i < d; ++i) row[i] += dout[r * d + i];
    }
}

template <typename T>
void rmsnorm_forward(T* out, T* rstd, const T* x, const T* w, int64_t rows, int64_t d, double eps) {
    for (int64_t r = 0; r < rows; ++r) {
        const T* xr = x + r * d;
        double ms = 0;
        for (int64_t i = 0; i < d; ++i) ms += double(xr[i]) * xr[i];
        const T s = static_cast<T>(1.0 / std::sqrt(ms / d + eps));
        rstd[r] = s;
        for (int64_t i = 0; i < d; ++i) out[r * d + i] = w[i] * (xr[i] * s);
    }
}

// With n = x * rstd and g = w * dout: dx = rstd * (g - n * mean(g * n)), dw = sum over rows of n * dout.
template <typename T>
void rmsnorm_backward(T* dx, T* dw, const T* dout, const T* x, const T* w, const T* rstd, int64_t rows, int64_t d) {
    for (int64_t r = 0; r < rows; ++r) {
        const T *xr = x + r * d, *dr = dout + r * d, s = rstd[r];
        double gn = 0;
        for (int64_t i = 0; i < d; ++i) gn += double(w[i] * dr[i]) * (xr[i] * s);
        const T mean = static_cast<T>(gn / d);
        for (int64_t i = 0; i < d; ++i) {
            const T n = xr[i] * s;
            dx[r * d + i] += s * (w[i] * dr[i] - n * mean);
            dw[i] += n * dr[i];
        }
    }
}

template <typename T>
void linear_forward(T* out, const T* in, const T* W, const T* bias, int64_t N, int64_t in_dim, int64_t out_dim,
                    int threads) {
    gemm<T>(false, true, N, out_dim, in_dim, 1, in, in_dim, W, in_dim, 0, out, out_dim, threads);
    if (bias)
        for (int64_t r = 0; r < N; ++r)
            for (int64_t o = 0; o < out_dim; ++o) out[r * out_dim + o] += bias[o];
}

template <typename T>
void linear_backward(T* din, T* dW, T* dbias, const T* dout, const T* in, const T* W, int64_t N, int64_t in_dim,
                     int64_t out_dim, int threads) {
    if (din) gemm<T>(false, false, N, in_dim, out_dim, 1, dout, out_dim, W, in_dim, 1, din, in_dim, threads);
    gemm<T>(true, false, out_dim, in_dim, N, 1, dout, out_dim, in, in_dim, 1, dW, in_dim, threads);
    if (dbias)
        for (int64_t r = 0; r < N; ++r)
            for (int64_t o = 0; o < out_dim; ++o) dbias[o] += dout[r * out_dim + o];
}

template <typename T>
void rope_tables(T* cos, T* sin, int64_t positions, int64_t head_dim, double theta) {
    const int64_t half = head_dim / 2;
    for (int64_t i = 0; i < half; ++i) {
        // The engine rounds the frequency to its working precision before taking the angle.
        const T inv_freq = static_cast<T>(1.0 / std::pow(theta, 2.0 * i / head_dim));
        for (int64_t p = 0; p < positions; ++p) {
            const double angle = double(p) * inv_freq;
            cos[p * half + i] = static_cast<T>(std::cos(angle));
            sin[p * half + i] = static_cast<T>(std::sin(angle));
        }
    }
}

namespace {

// Rotates every head of every row by its position's angles; `sign` -1 turns the other way.
template <typename T>
void rope_rotate(T* out, const T* in, const T* cos, const T* sin, int64_t B, int64_t T_, int64_t heads,
                 int64_t head_dim, T sign, bool accumulate) {
    const int64_t half = head_dim / 2;
    for (int64_t b = 0; b < B; ++b)
        for (int64_t t = 0; t < T_; ++t) {
            const T *c = cos + t * half, *s = sin + t * half;
            for (int64_t h = 0; h < heads; ++h) {
                const int64_t base = ((b * T_ + t) * heads + h) * head_dim;
                const T* x = in + base;
                T* y = out + base;
                for (int64_t i = 0; i < half; ++i) {
                    const T a = x[i], z = x[i + half], si = sign * s[i];
                    const T first = a * c[i] - z * si, second = z * c[i] + a * si;
                    if (accumulate) {
                        y[i] += first;
                        y[i + half] += second;
                    } else {
                        y[i] = first;
                        y[i + half] = second;
                    }
                }
            }
        }
}

}  // namespace

template <typename T>
void rope_forward(T* out, const T* in, const T* cos, const T* sin, int64_t B, int64_t T_, int64_t heads,
                  int64_t head_dim) {
    rope_rotate<T>(out, in, cos, sin, B, T_, heads, head_dim, T(1), false);
}

template <typename T>
void rope_backward(T* din, const T* dout, const T* cos, const T* sin, int64_t B, int64_t T_, int64_t heads,
                   int64_t head_dim) {
    rope_rotate<T>(din, dout, cos, sin, B, T_, heads, head_dim, T(-1), true);
}

// One job per (sequence, KV head): the query heads of a group run one after another, so the
// group's dk and dv are summed in a fixed order whatever the thread count. Each head's products
// are small single-threaded BLAS calls; the jobs are what is spread over the threads.
template <typename T>
void attention_forward(T* out, T* att, const T* q, const T* k, const T* v, const AttentionShape& s, int threads) {
    const int64_t T_ = s.T, hd = s.head_dim, group = s.n_heads / s.n_kv_heads;
    const int64_t qs = s.n_heads * hd, ks = s.n_kv_heads * hd;  // row strides
    const T scale = static_cast<T>(1.0 / std::sqrt(double(hd)));
    openblas_set_num_threads(1);
    parallel_for(s.B * s.n_kv_heads, 1, threads, [&](int64_t begin, int64_t end) {
        for (int64_t job = begin; job < end; ++job) {
            const int64_t b = job / s.n_kv_heads, kvh = job % s.n_kv_heads;
            const T *kb = k + b * T_ * ks + kvh * hd, *vb = v + b * T_ * ks + kvh * hd;
            for (int64_t h = kvh * group; h < (kvh + 1) * group; ++h) {
                const T* qb = q + b * T_ * qs + h * hd;
                T* p = att + (b * s.n_heads + h) * T_ * T_;
                blas_gemm<T>(false, true, T_, T_, hd, scale, qb, qs, kb, ks, 0, p, T_);
                for (int64_t t = 0; t < T_; ++t) {
                    T* row = p + t * T_;
                    const T m = *std::max_element(row, row + t + 1);
                    double sum = 0;
                    for (int64_t u = 0; u <= t; ++u) sum += (row[u] = std::exp(row[u] - m));
                    for (int64_t u = 0; u <= t; ++u) row[u] = static_cast<T>(row[u] / sum);
                    std::fill(row + t + 1, row + T_, T(0));
                }
                blas_gemm<T>(false, false, T_, hd, T_, 1, p, T_, vb, ks, 0, out + b * T_ * qs + h * hd, qs);
            }
        }
    });
}

// With P the probabilities and dP = dout V^T: dS = P * (dP - rowsum(P * dP)), dq = scale dS K,
// dk = scale dS^T Q, dv = P^T dout.
template <typename T>
void attention_backward(T* dq, T* dk, T* dv, const T* dout, const T* att, const T* q, const T* k, const T* v,
                        const AttentionShape& s, int threads) {
    const int64_t T_ = s.T, hd = s.head_dim, group = s.n_heads / s.n_kv_heads;
    const int64_t qs = s.n_heads * hd, ks = s.n_kv_heads * hd;
    const T scale = static_cast<T>(1.0 / std::sqrt(double(hd)));
    openblas_set_num_threads(1);
    parallel_for(s.B * s.n_kv_heads, 1, threads, [&](int64_t begin, int64_t end) {
        std::vector<T> ds(T_ * T_);
        for (int64_t job = begin; job < end; ++job) {
            const int64_t b = job / s.n_kv_heads, kvh = job % s.n_kv_heads;
            const T *kb = k + b * T_ * ks + kvh * hd, *vb = v + b * T_ * ks + kvh * hd;
            T *dkb = dk + b * T_ * ks + kvh * hd, *dvb = dv + b * T_ * ks + kvh * hd;
            for (int64_t h = kvh * group; h < (kvh + 1) * group; ++h) {
                const T *qb = q + b * T_ * qs + h * hd, *dob = dout + b * T_ * qs + h * hd;
                const T* p = att + (b * s.n_heads + h) * T_ * T_;
                blas_gemm<T>(false, true, T_, T_, hd, 1, dob, qs, vb, ks, 0, ds.data(), T_);
                for (int64_t t = 0; t < T_; ++t) {
                    const T* pr = p + t * T_;
                    T* dr = ds.data() + t * T_;
                    double dot = 0;
                    for (int64_t u = 0; u <= t; ++u) dot += double(pr[u]) * dr[u];
                    for (int64_t u = 0; u <= t; ++u) dr[u] = pr[u] * (dr[u] - static_cast<T>(dot));
                    std::fill(dr + t + 1, dr + T_, T(0));
                }
                blas_gemm<T>(false, false, T_, hd, T_, scale, ds.data(), T_, kb, ks, 1, dq + b * T_ * qs + h * hd, qs);
                blas_gemm<T>(true, false, T_, hd, T_, scale, ds.data(), T_, qb, qs, 1, dkb, ks);
                blas_gemm<T>(true, false, T_, hd, T_, 1, p, T_, dob, qs, 1, dvb, ks);
            }
        }
    });
}

template <typename T>
void swiglu_forward(T* out, const T* gate, const T* up, int64_t n, int threads) {
    parallel_for(n, kElementBlock, threads, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) out[i] = gate[i] / (T(1) + std::exp(-gate[i])) * up[i];
    });
}

// With sigma = 1 / (1 + e^-g): dup = dout * silu(g), dgate = dout * up * sigma * (1 + g (1 - sigma)).
template <typename T>
void swiglu_backward(T* dgate, T* dup, const T* dout, const T* gate, const T* up, int64_t n, int threads) {
    parallel_for(n, kElementBlock, threads, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
            const T g = gate[i], sigma = T(1) / (T(1) + std::exp(-g));
            dup[i] += dout[i] * g * sigma;
            dgate[i] += dout[i] * up[i] * sigma * (T(1) + g * (T(1) - sigma));
        }
    });
}

template <typename T>
void gelu_forward(T* out, const T* x, int64_t n) {
    for (int64_t i = 0; i < n; ++i) out[i] = x[i] * T(0.5) * (T(1) + std::erf(x[i] * T(M_SQRT1_2)));
}

// d/dx x Phi(x) = Phi(x) + x phi(x).
template <typename T>
void gelu_backward(T* dx, const T* dout, const T* x, int64_t n) {
    const T inv_sqrt_2pi = static_cast<T>(0.5 * M_2_SQRTPI * M_SQRT1_2);
    for (int64_t i = 0; i < n; ++i) {
        const T cdf = T(0.5) * (T(1) + std::erf(x[i] * T(M_SQRT1_2)));
        const T pdf = inv_sqrt_2pi * std::exp(T(-0.5) * x[i] * x[i]);
        dx[i] += dout[i] * (cdf + x[i] * pdf);
    }
}

template <typename T>
void residual_forward(T* out, const T* a, const T* b, int64_t n) {
    for (int64_t i = 0; i < n; ++i) out[i] = a[i] + b[i];
}

template <typename T>
void residual_backward(T* da, T* db, const T* dout, int64_t n) {
    for (int64_t i = 0; i < n; ++i) {
        da[i] += dout[i];
        db[i] += dout[i];
    }
}

namespace {

double selected_weight(const int64_t* targets, const float* weights, int64_t rows, const SoftTargets& soft) {
    double total = 0;
    for (int64_t r = 0; r < rows; ++r)
        if (targets[r] >= 0 || soft.has(r)) total += weights ? weights[r] : 1.0;
    return total;
}

}  // namespace

template <typename T>
double cross_entropy_forward(T* probs, const T* logits, const int64_t* targets, const float* weights, int64_t rows,
                             int64_t V, int threads, const SoftTargets& soft) {
    std::vector<double> row_loss(rows, 0.0);  // summed in row order below, whoever computed them
    parallel_for(rows, kSoftmaxRows, threads, [&](int64_t begin, int64_t end) {
        for (int64_t r = begin; r < end; ++r) {
            const T* z = logits + r * V;
            T* p = probs + r * V;
            const double w = weights ? weights[r] : 1.0;
            if (soft.has(r)) {  // softmax over the row's choices
                const int64_t* choice = soft.tokens + soft.begin[r];
                const int64_t n = soft.begin[r + 1] - soft.begin[r];
                T m = z[choice[0]];
                for (int64_t j = 1; j < n; ++j) m = std::max(m, z[choice[j]]);
                double sum = 0;
                for (int64_t j = 0; j < n; ++j) sum += std::exp(double(z[choice[j]] - m));
                std::fill(p, p + V, T(0));
                const double log_sum = std::log(sum);
                for (int64_t j = 0; j < n; ++j) {
                    const double log_p = double(z[choice[j]] - m) - log_sum;
                    p[choice[j]] = static_cast<T>(std::exp(log_p));
                    row_loss[r] -= w * soft.mass[soft.begin[r] + j] * log_p;
                }
                continue;
            }
            const T m = *std::max_element(z, z + V);
            double sum = 0;
            for (int64_t i = 0; i < V; ++i) sum += (p[i] = std::exp(z[i] - m));
            const T inv = static_cast<T>(1.0 / sum);
            for (int64_t i = 0; i < V; ++i) p[i] *= inv;
            // -log p[target] from the logits, not from the rounded probability.
            if (targets[r] >= 0) row_loss[r] = w * (std::log(sum) - double(z[targets[r]] - m));
        }
    });
    double loss = 0;
    for (double l : row_loss) loss += l;
    const double total = selected_weight(targets, weights, rows, soft);
    return total > 0 ? loss / total : 0.0;
}

template <typename T>
void cross_entropy_backward(T* dlogits, const T* probs, const int64_t* targets, const float* weights, int64_t rows,
                            int64_t V, double dloss, int threads, const SoftTargets& soft) {
    const double total = selected_weight(targets, weights, rows, soft);
    if (total <= 0) return;
    parallel_for(rows, kSoftmaxRows, threads, [&](int64_t begin, int64_t end) {
        for (int64_t r = begin; r < end; ++r) {
            const double scale = dloss * (weights ? weights[r] : 1.0) / total;
            const T* p = probs + r * V;
            T* d = dlogits + r * V;
            if (soft.has(r)) {
                double mass = 0;
                for (int64_t j = soft.begin[r]; j < soft.begin[r + 1]; ++j) mass += soft.mass[j];
                for (int64_t j = soft.begin[r]; j < soft.begin[r + 1]; ++j)
                    d[soft.tokens[j]] += static_cast<T>(scale * (mass * double(p[soft.tokens[j]]) - soft.mass[j]));
                continue;
            }
            if (targets[r] < 0) continue;
            for (int64_t i = 0; i < V; ++i) d[i] += static_cast<T>(scale) * p[i];
            d[targets[r]] -= static_cast<T>(scale);
        }
    });
}

#define INTERP_POLICY_OPS(T)                                                                                     \
    template void gemm<T>(bool, bool, int64_t, int64_t, int64_t, T, const T*, int64_t, const T*, int64_t, T, T*, \
                          int64_t, int);                                                                         \
    template void embedding_forward<T>(T*, const int64_t*, const T*, int64_t, int64_t);                          \
    template void embedding_backward<T>(T*, const T*, const int64_t*, int64_t, int64_t);                         \
    template void rmsnorm_forward<T>(T*, T*, const T*, const T*, int64_t, int64_t, double);                      \
    template void rmsnorm_backward<T>(T*, T*, const T*, const T*, const T*, const T*, int64_t, int64_t);         \
    template void linear_forward<T>(T*, const T*, const T*, const T*, int64_t, int64_t, int64_t, int);           \
    template void linear_backward<T>(T*, T*, T*, const T*, const T*, const T*, int64_t, int64_t, int64_t, int);  \
    template void rope_tables<T>(T*, T*, int64_t, int64_t, double);                                              \
    template void rope_forward<T>(T*, const T*, const T*, const T*, int64_t, int64_t, int64_t, int64_t);         \
    template void rope_backward<T>(T*, const T*, const T*, const T*, int64_t, int64_t, int64_t, int64_t);        \
    template void attention_forward<T>(T*, T*, const T*, const T*, const T*, const AttentionShape&, int);        \
    template void attention_backward<T>(T*, T*, T*, const T*, const T*, const T*, const T*, const T*,            \
                                        const AttentionShape&, int);                                             \
    template void swiglu_forward<T>(T*, const T*, const T*, int64_t, int);                                       \
    template void swiglu_backward<T>(T*, T*, const T*, const T*, const T*, int64_t, int);                        \
    template void gelu_forward<T>(T*, const T*, int64_t);                                                        \
    template void gelu_backward<T>(T*, const T*, const T*, int64_t);                                             \
    template void residual_forward<T>(T*, const T*, const T*, int64_t);                                          \
    template void residual_backward<T>(T*, T*, const T*, int64_t);                                               \
    template double cross_entropy_forward<T>(T*, const T*, const int64_t*, const float*, int64_t, int64_t, int,    \
                                             const SoftTargets&);                                             \
    template void cross_entropy_backward<T>(T*, const T*, const int64_t*, const float*, int64_t, int64_t, double, int, \
                                           const SoftTargets&);

INTERP_POLICY_OPS(float)
INTERP_POLICY_OPS(double)

}  // namespace interp::policy
