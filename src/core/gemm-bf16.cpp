#include "src/core/gemm-bf16.h"

#include "src/core/threads.h"

#include <algorithm>
#include <cstring>
#include <vector>

#include <immintrin.h>

// GCC 12's AVX-512 headers trip its own uninitialised-value warnings (_mm512_undefined_*).
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace interp::inline core {

namespace {

constexpr int64_t kMR = 8;     // rows of A per micro-tile (neurons)
constexpr int64_t kNR = 48;    // rows of B per micro-tile (vocabulary), three zmm of 16 lanes
constexpr int64_t kKC = 4096;  // depth per pass: a B micro-panel (kKC x kNR bf16, 384 KiB) stays in L2
                               // while every A micro-panel streams past it; C is written once per pass

// Pairs (k, k+1) of bf16 as one 32-bit word; the second half is zero past the end of a row.
inline uint32_t load_pair(const uint16_t* row, int64_t k, int64_t K) {
    if (k + 1 < K) {
        uint32_t v;
        std::memcpy(&v, row + k, 4);
        return v;
    }
    return k < K ? row[k] : 0;
}

// 16 rows x 16 pairs (32-bit words: row[r][p]) into out[p * width + r]: a 16 x 16 transpose in
// registers, 16 loads and 16 stores where the word-by-word copy below makes 256 of each.
__attribute__((target("avx512f"))) void transpose16(const uint16_t* const* row, int64_t k, uint32_t* out, int64_t width) {
    __m512i r[16], t[16], u[16], v[16];
    for (int i = 0; i < 16; ++i) r[i] = _mm512_loadu_si512(row[i] + k);
    for (int i = 0; i < 8; ++i) {
        t[2 * i] = _mm512_unpacklo_epi32(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_epi32(r[2 * i], r[2 * i + 1]);
    }
    for (int i = 0; i < 4; ++i) {
        u[4 * i] = _mm512_unpacklo_epi64(t[4 * i], t[4 * i + 2]);
        u[4 * i + 1] = _mm512_unpackhi_epi64(t[4 * i], t[4 * i + 2]);
        u[4 * i + 2] = _mm512_unpacklo_epi64(t[4 * i + 1], t[4 * i + 3]);
        u[4 * i + 3] = _mm512_unpackhi_epi64(t[4 * i + 1], t[4 * i + 3]);
    }
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 4; ++j) {
            v[8 * i + j] = _mm512_shuffle_i32x4(u[8 * i + j], u[8 * i + 4 + j], 0x88);
            v[8 * i + 4 + j] = _mm512_shuffle_i32x4(u[8 * i + j], u[8 * i + 4 + j], 0xdd);
        }
    for (int j = 0; j < 8; ++j) {
        _mm512_storeu_si512(out + j * width, _mm512_shuffle_i32x4(v[j], v[8 + j], 0x88));
        _mm512_storeu_si512(out + (8 + j) * width, _mm512_shuffle_i32x4(v[j], v[8 + j], 0xdd));
    }
}

// Packs rows [r0, r0 + rows) x depth [k0, k0 + kc) of a row-major matrix into micro-panels of
// `width` rows: panel j holds, for each pair p, the pairs of its rows side by side. Whole panels
// go 16 rows x 16 pairs at a time through transpose16, a group of 16 rows along the whole depth
// before the next: 16 row streams at a time rather than 48, which the hardware prefetcher keeps up
// with (its share of a bf16 DINOv2 profile went from 11% to 6%). The rest goes word by word, pairs
// in order while `width` row streams are read, which keeps both sides sequential.
void pack(const uint16_t* X, int64_t ld, int64_t r0, int64_t rows, int64_t k0, int64_t kc, int64_t K, int64_t width,
          uint32_t* dst) {
    const int64_t pairs = (kc + 1) / 2;
    std::vector<const uint16_t*> row(width);
    for (int64_t j = 0; j < rows; j += width) {
        uint32_t* panel = dst + (j / width) * pairs * width;
        const int64_t live = std::min(width, rows - j);
        for (int64_t r = 0; r < live; ++r) row[r] = X + (r0 + j + r) * ld;
        int64_t p = 0;
        if (live == width && width % 16 == 0) {  // blocks of 16 pairs that lie whole inside the rows
            const int64_t whole = std::min(pairs, (K - k0) / 2) / 16 * 16;  // pairs in blocks of 16 whole pairs
            for (int64_t g = 0; g < width; g += 16)
                for (int64_t q = 0; q < whole; q += 16) transpose16(row.data() + g, k0 + 2 * q, panel + q * width + g, width);
            p = whole;
        }
        for (; p < pairs; ++p) {
            uint32_t* out = panel + p * width;
            const int64_t k = k0 + 2 * p;
            if (k + 1 < K) {
                for (int64_t r = 0; r < live; ++r) std::memcpy(out + r, row[r] + k, 4);
            } else {
                for (int64_t r = 0; r < live; ++r) out[r] = load_pair(row[r], k, K);
            }
            for (int64_t r = live; r < width; ++r) out[r] = 0;
        }
    }
}

// Walks the cache lines of the next B panel's rows (row by row), one prefetch every 8 pairs of
// the micro-kernel, so that they come from memory while the current panel's tiles are computed:
// transpose16 went from 6.4% to 4.1% of a bf16 DINOv2 profile, from 6.7% to 5.9% of the prefill's
// (there the A panels streaming through L2 evict part of what was fetched). Prefetched in a burst
// before each tile instead, the same lines gained nothing.
struct NextRows {
    const char* row = nullptr;
    int64_t stride = 0, bytes = 0, offset = 0, rows_left = 0;

    void next() {
        if (rows_left == 0) return;
        _mm_prefetch(row + offset, _MM_HINT_T1);
        if ((offset += 64) >= bytes) offset = 0, row += stride, --rows_left;
    }
};

// C tile (mr x nr, at most kMR x kNR) = (accumulate ? C : 0) + A micro-panel * B micro-panel.
__attribute__((target("avx512f,avx512bw,avx512bf16"))) void micro_kernel(int64_t pairs, const uint32_t* a,
                                                                          const uint32_t* b, float* C, int64_t ldc,
                                                                          bool accumulate, int64_t mr, int64_t nr,
                                                                          NextRows& next) {
    __m512 acc[kMR][3];
    for (auto& row : acc)
        for (auto& v : row) v = _mm512_setzero_ps();
    for (int64_t p = 0; p < pairs; ++p) {
        if ((p & 7) == 0) next.next();
        const __m512bh b0 = (__m512bh)_mm512_loadu_si512(b + p * kNR);
        const __m512bh b1 = (__m512bh)_mm512_loadu_si512(b + p * kNR + 16);
        const __m512bh b2 = (__m512bh)_mm512_loadu_si512(b + p * kNR + 32);
        for (int64_t m = 0; m < kMR; ++m) {
            const __m512bh x = (__m512bh)_mm512_set1_epi32(static_cast<int>(a[p * kMR + m]));
            acc[m][0] = _mm512_dpbf16_ps(acc[m][0], x, b0);
            acc[m][1] = _mm512_dpbf16_ps(acc[m][1], x, b1);
            acc[m][2] = _mm512_dpbf16_ps(acc[m][2], x, b2);
        }
    }
    if (mr == kMR && nr == kNR) {
        for (int64_t m = 0; m < kMR; ++m)
            for (int j = 0; j < 3; ++j) {
                float* c = C + m * ldc + 16 * j;
                _mm512_storeu_ps(c, accumulate ? _mm512_add_ps(_mm512_loadu_ps(c), acc[m][j]) : acc[m][j]);
            }
        return;
    }
    alignas(64) float tile[kMR][kNR];
    for (int64_t m = 0; m < kMR; ++m)
        for (int j = 0; j < 3; ++j) _mm512_store_ps(&tile[m][16 * j], acc[m][j]);
    for (int64_t m = 0; m < mr; ++m)
        for (int64_t n = 0; n < nr; ++n) C[m * ldc + n] = (accumulate ? C[m * ldc + n] : 0.0f) + tile[m][n];
}

// One thread's share of a pass: packed A against rows [n0, n1) of B at depth [k0, k0 + kc).
void gemm_range(int64_t M, int64_t n0, int64_t n1, int64_t k0, int64_t kc, int64_t K, const uint32_t* a_pack,
                const uint16_t* B, int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    const int64_t pairs = (kc + 1) / 2;
    thread_local std::vector<uint32_t> b_panel;  // kept: the pool's threads outlive a call
    b_panel.resize(static_cast<size_t>(pairs * kNR));
    for (int64_t jr = n0; jr < n1; jr += kNR) {
        const int64_t nr = std::min(kNR, n1 - jr);
        pack(B, ldb, jr, nr, k0, kc, K, kNR, b_panel.data());
        NextRows next;
        if (jr + kNR < n1)  // the last panel's next is past the share: nothing to fetch
            next = {reinterpret_cast<const char*>(B + (jr + kNR) * ldb + k0), 2 * ldb, 2 * kc, 0, std::min(kNR, n1 - jr - kNR)};
        for (int64_t ir = 0; ir < M; ir += kMR)
            micro_kernel(pairs, a_pack + (ir / kMR) * pairs * kMR, b_panel.data(), C + ir * ldc + jr, ldc, accumulate,
                         std::min(kMR, M - ir), nr, next);
    }
}

}  // namespace

bool gemm_bf16_available() {
    static const bool available = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                                  __builtin_cpu_supports("avx512bf16");
    return available;
}

void gemm_bf16_abt(int64_t M, int64_t N, int64_t K, const uint16_t* A, int64_t lda, const uint16_t* B, int64_t ldb,
                   float* C, int64_t ldc, int threads) {
    if (M <= 0 || N <= 0) return;
    if (K <= 0) {
        for (int64_t m = 0; m < M; ++m) std::fill(C + m * ldc, C + m * ldc + N, 0.0f);
        return;
    }
    // Split N's micro-panels (kNR columns, the last maybe fewer) as evenly as they go: every
    // thread runs whole panels but the last one's, and none is left idle (shares rounded up to
    // whole panels gave N = 145 on 3 threads shares of 96, 49 and nothing).
    const int64_t n_panels = (N + kNR - 1) / kNR;
    const int64_t t = std::clamp<int64_t>(threads, 1, n_panels);
    const int64_t m_panels = (M + kMR - 1) / kMR;
    thread_local std::vector<uint32_t> a_pack;  // the caller's, kept between calls
    a_pack.resize(static_cast<size_t>(m_panels * kMR * ((std::min(K, kKC) + 1) / 2)));
    for (int64_t pc = 0; pc < K; pc += kKC) {
        const int64_t kc = std::min(kKC, K - pc), pairs = (kc + 1) / 2;
        uint32_t* a = a_pack.data();
        parallel_for(m_panels, 16, static_cast<int>(t), [&](int64_t b, int64_t e) {
            pack(A, lda, b * kMR, std::min(M, e * kMR) - b * kMR, pc, kc, K, kMR, a + b * kMR * pairs);
        });
        parallel_for(t, 1, static_cast<int>(t), [&](int64_t i, int64_t) {
            const int64_t n0 = i * n_panels / t * kNR, n1 = std::min(N, (i + 1) * n_panels / t * kNR);
            if (n0 < n1) gemm_range(M, n0, n1, pc, kc, K, a, B, ldb, C, ldc, pc > 0);
        });
    }
}

}  // namespace interp::core
