// A BF16 matrix product for CPUs with AVX512-BF16 (AMD Zen 4/5, Intel Sapphire Rapids): products
// of bf16 pairs accumulated in f32 by VDPBF16PS. This build of OpenBLAS has no sbgemm, and BF16
// weights (OpenVLA's dtype) are read straight from the memory map without conversion to f32.
// Blocked for this use (K in the thousands, large L2): A packed whole per pass, each B micro-panel
// packed once and held in L2 while every A micro-panel streams past it, an 8 x 48 register
// tile. Callers check gemm_bf16_available() and fall back to f32 when it answers false.
#pragma once

#include <cstdint>

namespace interp::inline core {

// True when this CPU executes AVX512-BF16 (checked at run time, once).
bool gemm_bf16_available();

// C[m][n] = sum_k A[m][k] * B[n][k] for m < M, n < N: C = A * B^T with A (M x K) and B (N x K)
// row-major bf16 (raw uint16 bit patterns, any alignment), C row-major f32 with leading dimension
// ldc. Results do not depend on `threads` (the work is split along N; each element's sum runs in
// the same order). Requires gemm_bf16_available().
void gemm_bf16_abt(int64_t M, int64_t N, int64_t K, const uint16_t* A, int64_t lda, const uint16_t* B, int64_t ldb,
                   float* C, int64_t ldc, int threads);

}  // namespace interp::core
