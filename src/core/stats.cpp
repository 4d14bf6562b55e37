#include "src/core/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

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

std::vector<Interval> bootstrap_mean_intervals(std::span<const double> rows, int columns, const Bootstrap& bootstrap) {
    const size_t width = static_cast<size_t>(columns), n = width ? rows.size() / width : 0;
    std::vector<Interval> out(width);
    std::vector<double> column(n);
    for (size_t c = 0; c < width; ++c) {
        for (size_t i = 0; i < n; ++i) column[i] = rows[i * width + c];
        out[c].lo = out[c].hi = mean_of(column);
    }
    if (n < 2) return out;
    std::mt19937_64 rng(bootstrap.seed);
    std::vector<std::vector<double>> means(width, std::vector<double>(bootstrap.resamples));
    std::vector<double> sums(width);
    for (int r = 0; r < bootstrap.resamples; ++r) {
        std::fill(sums.begin(), sums.end(), 0.0);
        for (size_t i = 0; i < n; ++i) {
            const size_t row = static_cast<size_t>((static_cast<unsigned __int128>(rng()) * n) >> 64);
            for (size_t c = 0; c < width; ++c) sums[c] += rows[row * width + c];
        }
        for (size_t c = 0; c < width; ++c) means[c][r] = sums[c] / static_cast<double>(n);
    }
    const double tail = 50.0 * (1.0 - bootstrap.level);
    for (size_t c = 0; c < width; ++c)
        out[c] = {percentile_linear(means[c], tail), percentile_linear(std::move(means[c]), 100.0 - tail)};
    return out;
}

Histogram histogram_of(std::span<const double> values, int bins) {
    Histogram h;
    if (!values.empty()) {
        h.lo = *std::min_element(values.begin(), values.end());
        h.hi = *std::max_element(values.begin(), values.end());
    }
    const double width = h.hi > h.lo ? (h.hi - h.lo) / bins : 1.0;
    for (int b = 0; b <= bins; ++b) h.edges.push_back(h.lo + b * width);
    h.counts.assign(bins, 0);
    for (double x : values) ++h.counts[std::min<int64_t>(bins - 1, static_cast<int64_t>((x - h.lo) / width))];
    return h;
}

double pearson(std::span<const double> a, std::span<const double> b) {
    const size_t n = std::min(a.size(), b.size());
    const auto constant = [n](std::span<const double> v) { return std::all_of(v.begin(), v.begin() + n, [&](double x) { return x == v[0]; }); };
    if (n < 2 || constant(a) || constant(b)) return std::numeric_limits<double>::quiet_NaN();
    const double ma = mean_of(a.first(n)), mb = mean_of(b.first(n));
    double sab = 0, saa = 0, sbb = 0;
    for (size_t i = 0; i < n; ++i) {
        sab += (a[i] - ma) * (b[i] - mb);
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
    }
    return std::clamp(sab / std::sqrt(saa * sbb), -1.0, 1.0);
}

namespace {

// 1-based ranks, tied values sharing their mean rank.
std::vector<double> ranks_of(std::span<const double> v) {
    std::vector<size_t> order(v.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return v[x] < v[y]; });
    std::vector<double> rank(v.size());
    for (size_t i = 0; i < order.size();) {
        size_t j = i;
        while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
        for (size_t k = i; k <= j; ++k) rank[order[k]] = 0.5 * double(i + j) + 1.0;
        i = j + 1;
    }
    return rank;
}

}  // namespace

double spearman(std::span<const double> a, std::span<const double> b) {
    const size_t n = std::min(a.size(), b.size());
    const std::vector<double> ra = ranks_of(a.first(n)), rb = ranks_of(b.first(n));
    return pearson(ra, rb);
}

}  // namespace interp::core
