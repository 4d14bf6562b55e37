// Descriptive statistics shared by the rollout summaries (sim), the steering metrics (steer) and
// the report, so that a "95th percentile" or a "± std" means the same everywhere.
#pragma once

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

}  // namespace interp::core
