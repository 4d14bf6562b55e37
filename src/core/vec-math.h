// Elementwise math for f32 hot loops, vectorised with AVX-512 where the build has it (scalar code
// of the same formulas elsewhere). An element's result does not depend on where it sits in its
// array: the tail is computed in masked lanes of the same vector code, not in scalar code, so
// splitting an array over threads leaves its bits as they are.
#pragma once

#include <cstdint>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace interp::inline core {

#if defined(__AVX512F__)
// exp(x) for x <= 0 (a softmax's z - max). Cody-Waite reduction to r in [-ln2/2, ln2/2] and a
// degree-7 Taylor polynomial: relative error below 2e-7. Arguments below -87 give exp(-87).
inline __m512 exp_nonpositive(__m512 x) {
    x = _mm512_max_ps(x, _mm512_set1_ps(-87.0f));
    const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504f)), _MM_FROUND_TO_NEAREST_INT);
    __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693145751953125f), x);
    r = _mm512_fnmadd_ps(n, _mm512_set1_ps(1.428606765330187e-06f), r);
    __m512 p = _mm512_set1_ps(1.0f / 5040);
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 720));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 120));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 24));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 6));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(0.5f));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
    p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
    return _mm512_scalef_ps(p, n);
}
#endif

// x[i] = x[i] Φ(x[i]) = x[i] (1 + erf(x[i] / √2)) / 2, the exact-erf GELU (PyTorch's
// nn.GELU()), with erf by Abramowitz & Stegun 7.1.26 (absolute error below 1.5e-7, so the
// GELU's relative error stays below about 3e-7).
void gelu_erf(float* x, int64_t n);

// x[i] = exp(x[i] - shift) for x[i] <= shift, a softmax's numerators; returns their sum (summed
// in 16 lanes, then in double, in an order that depends on n alone).
double exp_shifted(float* x, int64_t n, float shift);

}  // namespace interp::core
