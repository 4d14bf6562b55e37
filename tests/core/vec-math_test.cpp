// The vectorised elementwise math (src/core/vec-math.h) against libm in double, on whichever
// vector width this build has (AVX-512, AVX2 + FMA, or scalar): the GELU and the softmax's
// exp within their stated errors, and every element's bits the same wherever it sits in its
// array (the tails run in masked lanes of the same code), which keeps threads' splits bit-exact.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "src/core/vec-math.h"

using namespace interp;

namespace {

std::vector<float> ramp(int64_t n, float lo, float hi) {
    std::vector<float> x(n);
    for (int64_t i = 0; i < n; ++i) x[i] = lo + (hi - lo) * static_cast<float>(i) / static_cast<float>(std::max<int64_t>(1, n - 1));
    return x;
}

}  // namespace

TEST_CASE("vec-math: the exact-erf GELU within 3e-7 relative plus 3e-7 absolute of libm's, and the same bits at any offset") {
    const std::vector<float> x = ramp(4001, -12.0f, 12.0f);
    std::vector<float> y = x;
    gelu_erf(y.data(), static_cast<int64_t>(y.size()));
    double worst = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        const double v = x[i], want = 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
        // Where x < 0, 1 + erf cancels in float: an absolute error of about |x| / 2 ulp(1).
        worst = std::max(worst, std::abs(y[i] - want) / (3e-7 * std::abs(want) + 3e-7));
    }
    CHECK(worst <= 1.0);
    // Any start and length: the elements of a sub-array come out as they do in the whole array.
    for (int64_t start : {0, 1, 5, 13})
        for (int64_t n : {1, 7, 8, 9, 15, 16, 17, 31, 33}) {
            CAPTURE(start);
            CAPTURE(n);
            std::vector<float> part(x.begin() + start, x.begin() + start + n);
            gelu_erf(part.data(), n);
            CHECK(std::memcmp(part.data(), y.data() + start, n * sizeof(float)) == 0);
        }
}

TEST_CASE("vec-math: exp of a softmax's shifted logits within 2e-7 relative of libm's, their sum too, and the same bits at any offset") {
    const std::vector<float> x = ramp(3001, -100.0f, 3.0f);
    const float shift = 3.0f;
    std::vector<float> e = x;
    const double sum = exp_shifted(e.data(), static_cast<int64_t>(e.size()), shift);
    double worst = 0, want_sum = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        // Of the argument as float holds it (x - shift rounded). Below -87 the vector code gives
        // exp(-87) (1.6e-38), the scalar code exp or 0: a softmax term that small adds nothing.
        const float arg = x[i] - shift;
        want_sum += std::exp(double(x[i]) - shift);
        if (arg < -87.0f) {
            CHECK(e[i] <= 1.7e-38f);
            continue;
        }
        const double want = std::exp(double(arg));
        worst = std::max(worst, std::abs(e[i] - want) / want);
    }
    CHECK(worst <= 2e-7);
    CHECK(std::abs(sum - want_sum) <= 1e-6 * want_sum);
    for (int64_t start : {0, 3, 16})
        for (int64_t n : {1, 8, 9, 16, 17, 40}) {
            CAPTURE(start);
            CAPTURE(n);
            std::vector<float> part(x.begin() + start, x.begin() + start + n);
            exp_shifted(part.data(), n, shift);
            CHECK(std::memcmp(part.data(), e.data() + start, n * sizeof(float)) == 0);
        }
}
