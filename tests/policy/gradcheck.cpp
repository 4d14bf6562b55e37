#include "policy/gradcheck.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <doctest/doctest.h>

namespace test {

void check_gradient(const std::string& what, std::vector<double>& x, const std::vector<double>& analytic,
                    const std::function<double()>& loss, std::vector<int64_t> indices) {
    REQUIRE(analytic.size() == x.size());
    if (indices.empty())
        for (int64_t i = 0; i < static_cast<int64_t>(x.size()); ++i) indices.push_back(i);
    double numeric_norm = 0;
    for (int64_t i : indices) {
        const double saved = x[i];
        x[i] = saved + kStep;
        const double up = loss();
        x[i] = saved - kStep;
        const double down = loss();
        x[i] = saved;
        const double numeric = (up - down) / (2 * kStep);
        numeric_norm += numeric * numeric;
        const double err = std::abs(analytic[i] - numeric);
        const double allowed = kAbsTol + kRelTol * std::max(std::abs(analytic[i]), std::abs(numeric));
        if (err > allowed) {
            CAPTURE(what);
            CAPTURE(i);
            CAPTURE(analytic[i]);
            CAPTURE(numeric);
            CHECK(err <= allowed);
        }
    }
    CAPTURE(what);
    CHECK(numeric_norm > 0);
}

std::vector<double> random_values(int64_t n, uint64_t seed, double std) {
    std::mt19937_64 gen(seed);
    std::normal_distribution<double> normal(0.0, std);
    std::vector<double> v(n);
    for (auto& x : v) x = normal(gen);
    return v;
}

}  // namespace test
