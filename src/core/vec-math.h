// Elementwise math for f32 hot loops, vectorised with AVX-512 where the build has it, else with
// AVX2 and FMA (8 lanes: Zen 3, Haswell and later), else scalar code of the same formulas. An element's result does not depend on where it sits in its
// array: the tail is computed in masked lanes of the same vector code, not in scalar code, so
// splitting an array over threads leaves its bits as they are.
#pragma once

#include <cstdint>

#if defined(__AVX512F__) || (defined(__AVX2__) && defined(__FMA__))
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
#elif defined(__AVX2__) && defined(__FMA__)
#define INTERP_VEC8 1
// The same on 8 lanes. AVX2 has no scalef: 2^n is written into the exponent bits (n >= -126 for
// x >= -87, so it stays a normal number).
inline __m256 exp_nonpositive(__m256 x) {
    x = _mm256_max_ps(x, _mm256_set1_ps(-87.0f));
    const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504f)), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693145751953125f), x);
    r = _mm256_fnmadd_ps(n, _mm256_set1_ps(1.428606765330187e-06f), r);
    __m256 p = _mm256_set1_ps(1.0f / 5040);
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 720));
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 120));
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 24));
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f / 6));
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(0.5f));
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f));
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.0f));
    const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
    return _mm256_mul_ps(p, _mm256_castsi256_ps(bits));
}
// The mask of lanes [0, live) (all 8 for live >= 8), as _mm256_maskload_ps and maskstore take it.
inline __m256i first_lanes(int64_t live) {
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(live < 8 ? live : 8)), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}
#endif

// x[i] = x[i] Φ(x[i]) = x[i] (1 + erf(x[i] / √2)) / 2, the exact-erf GELU (PyTorch's
// nn.GELU()), with erf by Abramowitz & Stegun 7.1.26 (absolute error below 1.5e-7, so the
// GELU's relative error stays below about 3e-7).
void gelu_erf(float* x, int64_t n);

// x[i] = exp(x[i] - shift) for x[i] <= shift, a softmax's numerators; returns their sum (summed
// in the vector's lanes, then in double, in an order that depends on n alone).
double exp_shifted(float* x, int64_t n, float shift);

}  // namespace interp::core
