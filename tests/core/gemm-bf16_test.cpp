// The BF16 GEMM (src/core/gemm-bf16.h) against a float64 product of the same bf16 values, at shapes
// that reach each of its paths: whole and partial micro-tiles, the 16 x 16 packing transpose and
// the word-by-word tail (K odd, K not a multiple of 32), and depths past one pass (K > 4096).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "helpers.h"
#include "src/core/dtype.h"
#include "src/core/gemm-bf16.h"

using namespace interp;

namespace {

struct Product {
    std::vector<uint16_t> a16, b16;
};

Product operands(int64_t M, int64_t N, int64_t K, uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    Product p;
    for (int64_t i = 0; i < M * K; ++i) p.a16.push_back(f32_to_bf16(normal(rng)));
    for (int64_t i = 0; i < N * K; ++i) p.b16.push_back(f32_to_bf16(normal(rng)));
    return p;
}

// The worst |C - reference| over sum_k |a_k b_k| of each element.
double worst_error(const std::vector<float>& C, int64_t M, int64_t N, int64_t K, const Product& p) {
    double worst = 0;
    for (int64_t m = 0; m < M; ++m)
        for (int64_t n = 0; n < N; ++n) {
            double sum = 0, mass = 0;
            for (int64_t k = 0; k < K; ++k) {
                const double term = double(bf16_to_f32(p.a16[m * K + k])) * double(bf16_to_f32(p.b16[n * K + k]));
                sum += term;
                mass += std::abs(term);
            }
            worst = std::max(worst, std::abs(C[m * N + n] - sum) / mass);
        }
    return worst;
}

}  // namespace

TEST_CASE("gemm-bf16: the product matches float64 of the same bf16 values, on 1 and 3 threads alike, at every path's shapes") {
    if (!gemm_bf16_available()) return test::skip("this CPU lacks AVX512-BF16");
    struct Shape {
        int64_t M, N, K;
    };
    // 8 x 48 tiles whole and partial; K 64 (transposes only), 33 and 71 (odd: the tail), 4200 (two
    // passes); on 3 threads N = 97 is shared 48, 48 and 1 columns, and N = 145 48, 48 and 49 (the
    // shares must reach the last column).
    const Shape shapes[] = {{8, 48, 64}, {13, 100, 33}, {17, 96, 71}, {9, 50, 4200}, {20, 97, 40}, {11, 145, 40}, {1, 1, 1}};
    for (const Shape& s : shapes) {
        CAPTURE(s.M);
        CAPTURE(s.N);
        CAPTURE(s.K);
        const Product p = operands(s.M, s.N, s.K, static_cast<uint32_t>(s.M * 7919 + s.K));
        std::vector<float> c1(s.M * s.N), c3(s.M * s.N);
        gemm_bf16_abt(s.M, s.N, s.K, p.a16.data(), s.K, p.b16.data(), s.K, c1.data(), s.N, 1);
        gemm_bf16_abt(s.M, s.N, s.K, p.a16.data(), s.K, p.b16.data(), s.K, c3.data(), s.N, 3);
        CHECK(std::memcmp(c1.data(), c3.data(), c1.size() * 4) == 0);
        // bf16 x bf16 products are exact in f32: what is left is f32 summation, ~K * 2^-24.
        CHECK(worst_error(c1, s.M, s.N, s.K, p) <= 1e-6 * std::sqrt(double(s.K)));
    }
}
