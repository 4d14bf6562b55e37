// The operations of a training-time LLaMA, one `*_forward` / `*_backward` pair per operation, in
// the manner of llm.c: forward functions write their outputs (and what backward needs, such as
// RMSNorm's reciprocal RMS or attention's probabilities); backward functions ADD (+=) into the
// gradient buffers they are given, so callers zero gradients before a pass and several consumers
// of one tensor can accumulate into it. Matrices are row-major; a batch is B sequences of T
// positions, stored as B*T rows.
//
// The arithmetic mirrors src/model/engine.cpp (RMSNorm with a double mean square, rotate_half
// rotary pairs, SiLU as g / (1 + e^-g)), so a model trained here runs the same in the engine.
// Everything is instantiated for float (training) and double (finite-difference gradient checks).
// Matrix products go through OpenBLAS (sgemm / dgemm), one single-threaded call per fixed block of
// output rows; SwiGLU and the softmax rows go out in fixed blocks too, the loss is summed in row
// order, attention hands whole (sequence, KV head) groups to threads, and the sums over rows
// (RMSNorm's weight gradient, embedding scatter) stay serial. Which thread computes a block
// varies, what a block computes does not, so results are identical for any thread count.
#pragma once

#include <cstdint>

namespace interp::policy {

// C[M,N] = alpha * op(A) op(B) + beta * C, row-major; op transposes when the flag is set. Rows of C
// are computed in blocks of a fixed size spread over `threads`.
template <typename T>
void gemm(bool trans_a, bool trans_b, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
          int64_t ldb, T beta, T* C, int64_t ldc, int threads = 1);

// Token embedding: out[r] = table[ids[r]] for every row r whose id is >= 0. Rows with a negative
// id are left as they are (the prefix slots, which the projector fills).
template <typename T>
void embedding_forward(T* out, const int64_t* ids, const T* table, int64_t rows, int64_t d);
template <typename T>
void embedding_backward(T* dtable, const T* dout, const int64_t* ids, int64_t rows, int64_t d);

// RMSNorm (Hugging Face's LlamaRMSNorm): out = w * (x * rstd), rstd = 1 / sqrt(mean(x^2) + eps),
// row by row; rstd [rows] is kept for backward.
template <typename T>
void rmsnorm_forward(T* out, T* rstd, const T* x, const T* w, int64_t rows, int64_t d, double eps);
template <typename T>
void rmsnorm_backward(T* dx, T* dw, const T* dout, const T* x, const T* w, const T* rstd, int64_t rows, int64_t d);

// Linear layer: out[N, out_dim] = in[N, in_dim] W^T + bias, W [out_dim, in_dim] (PyTorch's
// nn.Linear layout), bias [out_dim] or null. Backward: din may be null (an input that needs no
// gradient); dbias must be null exactly when bias was.
template <typename T>
void linear_forward(T* out, const T* in, const T* W, const T* bias, int64_t N, int64_t in_dim, int64_t out_dim,
                    int threads = 1);
template <typename T>
void linear_backward(T* din, T* dW, T* dbias, const T* dout, const T* in, const T* W, int64_t N, int64_t in_dim,
                     int64_t out_dim, int threads = 1);

// Rotary tables for positions [0, positions): cos and sin [positions, head_dim / 2] of
// p * theta^(-2i / head_dim), computed as the engine computes them.
template <typename T>
void rope_tables(T* cos, T* sin, int64_t positions, int64_t head_dim, double theta);

// Rotary embedding, rotate_half pairing (dimension i turns with i + head_dim / 2), on x
// [B, T, heads, head_dim]; the position of row (b, t) is t. Backward is the inverse rotation.
template <typename T>
void rope_forward(T* out, const T* in, const T* cos, const T* sin, int64_t B, int64_t T_, int64_t heads,
                  int64_t head_dim);
template <typename T>
void rope_backward(T* din, const T* dout, const T* cos, const T* sin, int64_t B, int64_t T_, int64_t heads,
                   int64_t head_dim);

// Causal softmax attention with grouped-query heads: q and out [B, T, n_heads, head_dim], k and v
// [B, T, n_kv_heads, head_dim], query head h reads KV head h / (n_heads / n_kv_heads). att
// [B, n_heads, T, T] keeps the probabilities (zero above the diagonal) for backward.
struct AttentionShape {
    int64_t B, T, n_heads, n_kv_heads, head_dim;
};
template <typename T>
void attention_forward(T* out, T* att, const T* q, const T* k, const T* v, const AttentionShape& s, int threads);
template <typename T>
void attention_backward(T* dq, T* dk, T* dv, const T* dout, const T* att, const T* q, const T* k, const T* v,
                        const AttentionShape& s, int threads);

// SwiGLU: out = silu(gate) * up, silu(g) = g / (1 + e^-g).
template <typename T>
void swiglu_forward(T* out, const T* gate, const T* up, int64_t n, int threads = 1);
template <typename T>
void swiglu_backward(T* dgate, T* dup, const T* dout, const T* gate, const T* up, int64_t n, int threads = 1);

// GELU, the exact (erf) form of PyTorch's nn.GELU: out = x * Phi(x). The projector's activation.
template <typename T>
void gelu_forward(T* out, const T* x, int64_t n);
template <typename T>
void gelu_backward(T* dx, const T* dout, const T* x, int64_t n);

// Residual connection: out = a + b.
template <typename T>
void residual_forward(T* out, const T* a, const T* b, int64_t n);
template <typename T>
void residual_backward(T* da, T* db, const T* dout, int64_t n);

// Soft targets: a target distribution over a few choices for some rows, as compressed rows: row
// r's choices and their masses are tokens[begin[r] .. begin[r+1]) and mass[...] (begin has rows +
// 1 entries; a row's tokens are distinct, masses may be 0). A row with choices has no hard target
// (targets[r] == -1), and its softmax runs over its choices only: the embedded VLA decodes each
// slot of its action phrase under the grammar (a slot's words are its only choices), and trains
// the same way, so that the expected command over a slot's words reproduces the expert's.
struct SoftTargets {
    const int64_t* begin = nullptr;
    const int64_t* tokens = nullptr;
    const float* mass = nullptr;
    bool has(int64_t r) const { return begin && begin[r + 1] > begin[r]; }
};

// Softmax cross-entropy over selected rows; a row is selected when it has a hard target
// (targets[r] >= 0) or soft targets. probs = softmax(logits) row by row, over the whole row for
// a hard target (and for unselected rows), over the row's choices for soft targets (0 elsewhere).
// The loss is sum_r w_r * l_r / sum_r w_r over the selected rows, w_r = weights[r] (or 1 when
// weights is null), l_r = -log probs[r][targets[r]] for a hard target and -sum_j mass_j log
// probs[r][token_j] for soft ones. Returns 0 when no row is selected. Backward writes dlogits +=
// dloss * w_r / sum w * (probs[r] - onehot(targets[r])) on hard rows and, on soft rows, at each
// choice j, dloss * w_r / sum w * (probs[r][token_j] * sum_i mass_i - mass_j).
template <typename T>
double cross_entropy_forward(T* probs, const T* logits, const int64_t* targets, const float* weights, int64_t rows,
                             int64_t V, int threads = 1, const SoftTargets& soft = {});
template <typename T>
void cross_entropy_backward(T* dlogits, const T* probs, const int64_t* targets, const float* weights, int64_t rows,
                            int64_t V, double dloss, int threads = 1, const SoftTargets& soft = {});

}  // namespace interp::policy
