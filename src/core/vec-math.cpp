#include "src/core/vec-math.h"

#include <cmath>

// GCC 12's AVX-512 headers trip its own uninitialised-value warnings (_mm512_undefined_ps).
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace interp::inline core {

namespace {

// Abramowitz & Stegun 7.1.26: erf(u) = 1 - t (a1 + t (a2 + t (a3 + t (a4 + t a5)))) exp(-u^2),
// t = 1 / (1 + p u), for u >= 0.
constexpr float kP = 0.3275911f, kA1 = 0.254829592f, kA2 = -0.284496736f, kA3 = 1.421413741f, kA4 = -1.453152027f,
                kA5 = 1.061405429f;
constexpr float kInvSqrt2 = 0.70710678118654752f;

#if defined(__AVX512F__)
inline __m512 gelu16(__m512 x) {
    const __m512 u = _mm512_abs_ps(_mm512_mul_ps(x, _mm512_set1_ps(kInvSqrt2)));
    const __m512 t = _mm512_div_ps(_mm512_set1_ps(1.0f), _mm512_fmadd_ps(_mm512_set1_ps(kP), u, _mm512_set1_ps(1.0f)));
    __m512 poly = _mm512_fmadd_ps(_mm512_set1_ps(kA5), t, _mm512_set1_ps(kA4));
    poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA3));
    poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA2));
    poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kA1));
    poly = _mm512_mul_ps(poly, t);
    const __m512 e = exp_nonpositive(_mm512_sub_ps(_mm512_setzero_ps(), _mm512_mul_ps(u, u)));
    __m512 erf = _mm512_fnmadd_ps(poly, e, _mm512_set1_ps(1.0f));       // erf(|x| / √2)
    erf = _mm512_mask_sub_ps(erf, _mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_LT_OQ), _mm512_setzero_ps(), erf);
    return _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(0.5f), x), _mm512_add_ps(_mm512_set1_ps(1.0f), erf));
}
#elif defined(INTERP_VEC8)
inline __m256 gelu8(__m256 x) {
    const __m256 u = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), _mm256_mul_ps(x, _mm256_set1_ps(kInvSqrt2)));
    const __m256 t = _mm256_div_ps(_mm256_set1_ps(1.0f), _mm256_fmadd_ps(_mm256_set1_ps(kP), u, _mm256_set1_ps(1.0f)));
    __m256 poly = _mm256_fmadd_ps(_mm256_set1_ps(kA5), t, _mm256_set1_ps(kA4));
    poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA3));
    poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA2));
    poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kA1));
    poly = _mm256_mul_ps(poly, t);
    const __m256 e = exp_nonpositive(_mm256_sub_ps(_mm256_setzero_ps(), _mm256_mul_ps(u, u)));
    __m256 erf = _mm256_fnmadd_ps(poly, e, _mm256_set1_ps(1.0f));  // erf(|x| / √2), then x's sign
    erf = _mm256_or_ps(erf, _mm256_and_ps(x, _mm256_set1_ps(-0.0f)));
    return _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), x), _mm256_add_ps(_mm256_set1_ps(1.0f), erf));
}
#else
inline float gelu1(float x) {
    const float u = std::fabs(x * kInvSqrt2), t = 1.0f / (1.0f + kP * u);
    const float poly = t * (kA1 + t * (kA2 + t * (kA3 + t * (kA4 + t * kA5))));
    const float erf = 1.0f - poly * std::exp(-u * u);
    return 0.5f * x * (1.0f + (x < 0 ? -erf : erf));
}
#endif

}  // namespace

void gelu_erf(float* x, int64_t n) {
#if defined(__AVX512F__)
    for (int64_t i = 0; i < n; i += 16) {
        const __mmask16 live = n - i >= 16 ? 0xffff : static_cast<__mmask16>((1u << (n - i)) - 1);
        _mm512_mask_storeu_ps(x + i, live, gelu16(_mm512_maskz_loadu_ps(live, x + i)));
    }
#elif defined(INTERP_VEC8)
    for (int64_t i = 0; i < n; i += 8) {
        const __m256i live = first_lanes(n - i);
        _mm256_maskstore_ps(x + i, live, gelu8(_mm256_maskload_ps(x + i, live)));
    }
#else
    for (int64_t i = 0; i < n; ++i) x[i] = gelu1(x[i]);
#endif
}

double exp_shifted(float* x, int64_t n, float shift) {
#if defined(__AVX512F__)
    const __m512 s = _mm512_set1_ps(shift);
    __m512 acc = _mm512_setzero_ps();
    for (int64_t i = 0; i < n; i += 16) {
        const __mmask16 live = n - i >= 16 ? 0xffff : static_cast<__mmask16>((1u << (n - i)) - 1);
        const __m512 e = exp_nonpositive(_mm512_sub_ps(_mm512_maskz_loadu_ps(live, x + i), s));
        _mm512_mask_storeu_ps(x + i, live, e);
        acc = _mm512_add_ps(acc, _mm512_maskz_mov_ps(live, e));
    }
    alignas(64) float lanes[16];
    _mm512_store_ps(lanes, acc);
    double sum = 0;
    for (float v : lanes) sum += v;
    return sum;
#elif defined(INTERP_VEC8)
    const __m256 s = _mm256_set1_ps(shift);
    __m256 acc = _mm256_setzero_ps();
    for (int64_t i = 0; i < n; i += 8) {
        const __m256i live = first_lanes(n - i);
        const __m256 e = _mm256_and_ps(exp_nonpositive(_mm256_sub_ps(_mm256_maskload_ps(x + i, live), s)), _mm256_castsi256_ps(live));
        _mm256_maskstore_ps(x + i, live, e);
        acc = _mm256_add_ps(acc, e);
    }
    alignas(32) float lanes[8];
    _mm256_store_ps(lanes, acc);
    double sum = 0;
    for (float v : lanes) sum += v;
    return sum;
#else
    double sum = 0;
    for (int64_t i = 0; i < n; ++i) sum += (x[i] = std::exp(x[i] - shift));
    return sum;
#endif
}

}  // namespace interp::core
