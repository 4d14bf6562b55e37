// Descriptive statistics shared by the rollout summaries (sim), the steering metrics (steer) and
// the report, so that a "95th percentile" or a "± std" means the same everywhere.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace interp::inline core {

// Arithmetic mean; 0 for no values.
double mean_of(std::span<const double> values);

// Sample standard deviation (n - 1 in the denominator, as numpy.std(ddof=1)); 0 for fewer than
// two values.
double sample_std(std::span<const double> values);

// numpy.percentile(values, q) with its default (linear) interpolation: with the n values sorted,
// x[j] + f * (x[j+1] - x[j]) where j + f = q / 100 * (n - 1), j whole. 0 for no values.
double percentile_linear(std::vector<double> values, double q);

// `bins` equal bins from the smallest value to the largest (the largest in the last bin; one bin
// of width 1 from the value when all are equal): bins + 1 edges and a count per bin.
struct Histogram {
    double lo = 0, hi = 0;
    std::vector<double> edges;
    std::vector<int64_t> counts;
};
Histogram histogram_of(std::span<const double> values, int bins);

// Pearson's correlation of two equally long series, and Spearman's: Pearson's of their ranks,
// ties given their mean rank. NaN where it is undefined: either series constant, or shorter than 2
// (a JSON file holds it as null, a table shows it as n/a).
double pearson(std::span<const double> a, std::span<const double> b);
double spearman(std::span<const double> a, std::span<const double> b);

// A closed interval [lo, hi].
struct Interval {
    double lo = 0, hi = 0;
    bool contains(double x) const { return lo <= x && x <= hi; }
};

// The percentile bootstrap: `resamples` resamples of n rows drawn with replacement, the same ones
// for every column, so that intervals of several statistics of one sample come from one bootstrap.
// Draws come from std::mt19937_64 seeded with `seed`, each row index as floor(u * n / 2^64) of
// its 64-bit output u: both are fixed by the standard, so an interval is the same bytes on every
// platform and run.
struct Bootstrap {
    uint64_t seed = 0;
    int resamples = 2000;
    double level = 0.95;
};

// For each column of `rows` (n rows of `columns` values, row after row), the interval of the
// column's mean: the (1 - level) / 2 and (1 + level) / 2 percentiles (percentile_linear) of the
// resamples' means. Both ends are the mean itself with fewer than two rows.
std::vector<Interval> bootstrap_mean_intervals(std::span<const double> rows, int columns, const Bootstrap& bootstrap);

}  // namespace interp::core
