#include "src/steer/eval-summary.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <utility>

namespace interp::steer {

namespace {

using Key = std::pair<int64_t, uint64_t>;  // (task, seed)

bool same_group(const EpisodeRecord& e, const SummaryRow& r) {
    return e.suite == r.suite && e.method == r.method && e.control == r.control && (r.task < 0 || e.task == r.task);
}

SummaryRow summarize_group(const std::vector<EpisodeRecord>& episodes, SummaryRow row) {
    std::vector<EpisodeMetrics> metrics;
    std::vector<Key> keys;
    for (const EpisodeRecord& e : episodes)
        if (same_group(e, row)) metrics.push_back(e.metrics), keys.emplace_back(e.task, e.seed);
    row.metrics = summarize(metrics);
    if (row.method == kBaselineMethod && row.control < 0) return row;
    std::map<Key, const EpisodeMetrics*> base;
    for (const EpisodeRecord& e : episodes)
        if (e.suite == row.suite && e.method == kBaselineMethod && e.control < 0 && e.task >= 0)
            base.emplace(Key{e.task, e.seed}, &e.metrics);
    std::vector<EpisodeMetrics> steered, unsteered;
    for (size_t i = 0; i < keys.size(); ++i)
        if (auto it = base.find(keys[i]); it != base.end()) steered.push_back(metrics[i]), unsteered.push_back(*it->second);
    row.pairs = static_cast<int>(steered.size());
    if (row.pairs > 0) row.paired = paired_difference(steered, unsteered);
    return row;
}

}  // namespace

std::vector<SummaryRow> summarize_episodes(const std::vector<EpisodeRecord>& episodes, bool per_task) {
    std::vector<std::tuple<std::string, std::string, int>> groups;
    for (const EpisodeRecord& e : episodes)
        if (std::find(groups.begin(), groups.end(), std::tuple{e.suite, e.method, e.control}) == groups.end())
            groups.emplace_back(e.suite, e.method, e.control);
    std::vector<SummaryRow> rows;
    for (const auto& [suite, method, control] : groups) {
        SummaryRow all;
        all.suite = suite, all.method = method, all.control = control;
        rows.push_back(summarize_group(episodes, all));
        if (!per_task) continue;
        std::vector<int64_t> tasks;
        for (const EpisodeRecord& e : episodes)
            if (same_group(e, all) && std::find(tasks.begin(), tasks.end(), e.task) == tasks.end()) {
                tasks.push_back(e.task);
                SummaryRow one = all;
                one.task = e.task, one.task_name = e.task_name;
                rows.push_back(summarize_group(episodes, one));
            }
    }
    return rows;
}

std::string steering_direction(const SummaryRow& row) {
    bool hooked = false;
    for (int a = 0; a < 3; ++a) {
        const Estimate& e = row.metrics[axis_metric(Metric::hook_x, a)];
        hooked = hooked || e.mean != 0 || e.std != 0;
    }
    if (!hooked && row.pairs == 0) return "";
    const MetricsSummary& m = hooked ? row.metrics : row.paired;
    const Metric first = hooked ? Metric::hook_x : Metric::move_x;
    int best = 0;
    for (int a = 1; a < 3; ++a)
        if (std::abs(m[axis_metric(first, a)].mean) > std::abs(m[axis_metric(first, best)].mean)) best = a;
    const Estimate& e = m[axis_metric(first, best)];
    if (e.ci.lo <= 0 && e.ci.hi >= 0) return "0";
    return std::string(e.mean > 0 ? "+" : "-") + "xyz"[best];
}

std::vector<NullComparison> compare_to_controls(const std::vector<SummaryRow>& rows) {
    std::vector<NullComparison> out;
    for (const SummaryRow& set : rows) {
        if (set.control >= 0 || set.task >= 0) continue;
        std::vector<const SummaryRow*> controls;
        for (const SummaryRow& r : rows)
            if (r.control >= 0 && r.task < 0 && r.suite == set.suite && r.method == set.method) controls.push_back(&r);
        if (controls.empty()) continue;
        std::sort(controls.begin(), controls.end(), [](const SummaryRow* a, const SummaryRow* b) { return a->control < b->control; });
        const bool paired = set.pairs > 0;
        auto effect = [&](const SummaryRow& r, Metric m) { return paired ? r.paired[m].mean : r.metrics[m].mean; };
        for (int m = 0; m < kMetricCount; ++m) {
            NullComparison c;
            c.suite = set.suite, c.method = set.method, c.metric = static_cast<Metric>(m), c.paired = paired;
            c.set_effect = effect(set, c.metric);
            int above = 0, at_least = 0, at_most = 0;
            for (const SummaryRow* r : controls) {
                const double v = effect(*r, c.metric);
                c.null_effects.push_back(v);
                above += v > c.set_effect, at_least += v >= c.set_effect, at_most += v <= c.set_effect;
            }
            const double n = static_cast<double>(controls.size()) + 1.0;
            c.rank = 1 + above;
            c.p_upper = (1.0 + at_least) / n;
            c.p_lower = (1.0 + at_most) / n;
            out.push_back(std::move(c));
        }
    }
    return out;
}

}  // namespace interp::steer
