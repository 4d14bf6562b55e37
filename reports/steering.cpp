#include "reports/steering.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/stats.h"
#include "src/steer/metrics.h"

namespace interp::reports {

namespace {

using steer::EvalEpisode;

// The mean over episodes of a trace, step by step, as far as every episode reaches.
std::vector<double> mean_trace(const std::vector<const std::vector<double>*>& traces) {
    size_t n = SIZE_MAX;
    for (const auto* t : traces) n = std::min(n, t->size());
    if (traces.empty() || n == SIZE_MAX) return {};
    std::vector<double> m(n, 0.0);
    for (const auto* t : traces)
        for (size_t i = 0; i < n; ++i) m[i] += (*t)[i] / traces.size();
    return m;
}

// How the steered quantity is measured: height (m) with its threshold, or speed (cm/s).
struct Measure {
    bool height = false;
    double dt = 0.05, threshold = 0.0;

    const std::vector<double>& quantity(const EvalEpisode& e) const { return height ? e.height_m : e.speed_cm_s; }
};

// The distinct values of a field, in order of first appearance.
std::vector<std::string> in_order_of_appearance(const std::vector<EvalEpisode>& episodes, std::string EvalEpisode::*field) {
    std::vector<std::string> seen;
    for (const auto& e : episodes)
        if (std::find(seen.begin(), seen.end(), e.*field) == seen.end()) seen.push_back(e.*field);
    return seen;
}

std::string percent_interval(const steer::Estimate& e, bool sign) {
    return steer::format_interval({100 * e.mean, 100 * e.std, {100 * e.ci.lo, 100 * e.ci.hi}}, 0, sign);
}

// A suite's table: per method with the set (controls are drawn, not tabled), the metrics of the
// concept as mean [95% interval], and the differences from unsteered on the same episodes.
SteeringTable suite_table(const std::vector<steer::SummaryRow>& rows, const std::string& suite, const Measure& m) {
    using steer::Metric;
    const std::vector<Metric> metrics = m.height ? std::vector<Metric>{Metric::height_mean, Metric::height_p95, Metric::aat}
                                                 : std::vector<Metric>{Metric::speed_mean, Metric::sat};
    SteeringTable t;
    t.suite = suite;
    t.columns = m.height ? std::vector<std::string>{"Height (m)", "95th pct (m)", "AAT (m·s)", "SR (%)", "Δ height (m)", "Δ SR (pts)"}
                         : std::vector<std::string>{"Speed (cm/s)", "SAT (cm/s)", "SR (%)", "Δ speed (cm/s)", "Δ SR (pts)"};
    for (const steer::SummaryRow& r : rows) {
        if (r.suite != suite || r.control >= 0) continue;
        std::vector<std::string> row = {r.method};
        for (Metric metric : metrics) row.push_back(steer::format_interval(r.metrics[metric], m.height ? 3 : 1));
        row.push_back(percent_interval(r.metrics[Metric::success], false));
        row.push_back(r.pairs ? steer::format_interval(r.paired[metrics[0]], m.height ? 3 : 1, true) : "");
        row.push_back(r.pairs ? percent_interval(r.paired[Metric::success], true) : "");
        t.rows.push_back(std::move(row));
    }
    return t;
}

// The series of the figures, one per method over all suites.
struct FigureSeries {
    std::vector<Series> quantity, alpha, tradeoff;  // mean trace, mean alpha, success against level
};

FigureSeries figure_series(const std::vector<EvalEpisode>& episodes, const std::vector<std::string>& methods,
                           const Measure& measure) {
    FigureSeries out;
    for (size_t m = 0; m < methods.size(); ++m) {
        const std::string& method = methods[m];
        std::vector<const std::vector<double>*> q, a;
        double succ = 0, level = 0, n = 0;
        for (const auto& e : episodes) {
            if (e.method != method) continue;
            q.push_back(&measure.quantity(e));
            if (!e.alpha.empty()) a.push_back(&e.alpha);
            succ += e.success, level += mean_of(measure.quantity(e)), ++n;
        }
        auto with_time = [&](std::vector<double> y) {
            Series s{method, {}, std::move(y), static_cast<int>(m)};
            for (size_t i = 0; i < s.y.size(); ++i) s.x.push_back(i * measure.dt);
            return s;
        };
        out.quantity.push_back(with_time(mean_trace(q)));
        if (a.size() == q.size()) out.alpha.push_back(with_time(mean_trace(a)));
        out.tradeoff.push_back({method, {level / n}, {succ / n}, static_cast<int>(m)});
    }
    return out;
}

// The steered quantity and alpha over time, and success against the quantity, with captions.
void add_figures(SteeringSection& out, const FigureSeries& f, bool height, const std::string& dir,
                 const std::string& tag) {
    const std::string unit = height ? "height (m)" : "speed (cm/s)";
    out.figures.push_back(figure_lines(dir, tag + "-trace.png", f.quantity, "time (s)", unit,
                                       cat(out.concept_name, " over time, mean across episodes")));
    out.captions.push_back(cat("End-effector ", out.concept_name, " over time per method (mean across episodes)."));
    if (!f.alpha.empty()) {
        out.figures.push_back(figure_lines(dir, tag + "-alpha.png", f.alpha, "time (s)", "alpha", "steering coefficient over time"));
        out.captions.push_back("The steering coefficient α(t) per controller (mean across episodes).");
    }
    out.figures.push_back(figure_points(dir, tag + "-tradeoff.png", f.tradeoff, cat("mean ", unit), "success rate",
                                        "success against steering"));
    out.captions.push_back(cat("Success rate against the mean ", out.concept_name, " reached, one point per method."));
}

}  // namespace

SteeringSection steering_section(const steer::EvalFile& eval, const std::string& dir, const std::string& tag) {
    SteeringSection out;
    out.source = eval.path;
    out.concept_name = eval.concept_name;
    const Measure measure{out.concept_name == "height", eval.dt_s, eval.height_threshold_m};
    const std::vector<std::string> methods = in_order_of_appearance(eval.episodes, &EvalEpisode::method);
    const std::vector<steer::SummaryRow> rows = steer::summarize_episodes(steer::episode_records(eval), false);
    for (const auto& suite : in_order_of_appearance(eval.episodes, &EvalEpisode::suite))
        out.tables.push_back(suite_table(rows, suite, measure));
    add_figures(out, figure_series(eval.episodes, methods, measure), measure.height, dir, tag);
    return out;
}

}  // namespace interp::reports
