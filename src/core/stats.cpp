#include "src/core/stats.h"

#include <algorithm>
#include <cmath>

namespace interp::inline core {

double mean_of(std::span<const double> values) {
    double sum = 0;
    for (double x : values) sum += x;
    return values.empty() ? 0.0 : sum / static_cast<double>(values.size());
}

double sample_std(std::span<const double> values) {
    if (values.size() < 2) return 0.0;
    const double m = mean_of(values);
    double squares = 0;
    for (double x : values) squares += (x - m) * (x - m);
    return std::sqrt(squares / static_cast<double>(values.size() - 1));
}

double percentile_linear(std::vector<double> values, double q) {
    if (values.empty()) return 0.0;
    std::sort(values.begin(), values.end());
    const double rank = q / 100.0 * static_cast<double>(values.size() - 1);
    const size_t below = static_cast<size_t>(std::floor(rank));
    const size_t above = std::min(below + 1, values.size() - 1);
    return values[below] + (rank - static_cast<double>(below)) * (values[above] - values[below]);
}

}  // namespace interp::core
