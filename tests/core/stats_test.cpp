// Pearson's and Spearman's correlations (src/core/stats.h) against values worked by hand, and
// undefined (NaN) where a series is constant or too short: a correlation with a command that
// never varied is no finding, and the evidence's tables and report say n/a for it.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "src/core/stats.h"

using interp::pearson;
using interp::spearman;

TEST_CASE("stats: Pearson's and Spearman's r, and NaN for a constant or single-value series") {
    const std::vector<double> x = {1, 2, 3, 4, 5}, up = {2, 4, 6, 8, 10}, down = {5, 3, 1, -1, -3};
    CHECK(pearson(x, up) == doctest::Approx(1.0));
    CHECK(pearson(x, down) == doctest::Approx(-1.0));
    // x against {1, 3, 2, 5, 4}: deviations (-2..2) · (-2, 0, -1, 2, 1) = 8 over sqrt(10 · 10).
    const std::vector<double> shuffled = {1, 3, 2, 5, 4};
    CHECK(pearson(x, shuffled) == doctest::Approx(0.8));
    // Spearman's of a monotone but curved series is 1, where Pearson's is below it.
    const std::vector<double> cubed = {1, 8, 27, 64, 125};
    CHECK(spearman(x, cubed) == doctest::Approx(1.0));
    CHECK(pearson(x, cubed) < 0.99);
    // Ties share their mean rank: {1, 1, 2} ranks as {1.5, 1.5, 3}.
    CHECK(spearman(std::vector<double>{1, 2, 3}, std::vector<double>{1, 1, 2}) == doctest::Approx(pearson(std::vector<double>{1, 2, 3}, std::vector<double>{1.5, 1.5, 3})));

    const std::vector<double> flat = {0.25, 0.25, 0.25, 0.25, 0.25};
    CHECK(std::isnan(pearson(x, flat)));
    CHECK(std::isnan(pearson(flat, x)));
    CHECK(std::isnan(spearman(x, flat)));
    CHECK(std::isnan(pearson(std::vector<double>{1}, std::vector<double>{2})));
    // A constant series whose mean does not round to its value is still constant, not r ≈ 1e-15.
    const std::vector<double> tenth(7, 0.1), ramp = {0, 1, 2, 3, 4, 5, 6};
    CHECK(std::isnan(pearson(ramp, tenth)));
}
