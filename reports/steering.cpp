#include "reports/steering.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <tuple>

#include "src/core/error.h"
#include "src/core/stats.h"
#include "src/steer/eval-summary.h"
#include "src/steer/metrics.h"

namespace interp::reports {

namespace {

using steer::EvalEpisode;
using steer::Metric;

// The episodes of one concept on one suite, from every file that has them.
struct Pool {
    std::string concept_name, suite;
    double dt = 0.05;
    std::vector<std::string> sources;
    std::vector<const EvalEpisode*> episodes;
    std::vector<steer::EpisodeRecord> records;  // episodes[i]'s
    bool height() const { return concept_name == "height"; }
};

std::vector<Pool> pools_of(const std::vector<steer::EvalFile>& evals) {
    std::vector<Pool> pools;
    std::set<std::tuple<std::string, std::string, std::string, int, int64_t, uint64_t>> seen;
    for (const steer::EvalFile& file : evals) {
        const std::vector<steer::EpisodeRecord> records = steer::episode_records(file);
        for (size_t i = 0; i < file.episodes.size(); ++i) {
            const EvalEpisode& e = file.episodes[i];
            // The same episode in two files (each file's own unsteered baseline) counts once.
            if (e.task >= 0 && !seen.insert({file.concept_name, e.suite, e.method, e.control, e.task, e.seed}).second) continue;
            auto it = std::find_if(pools.begin(), pools.end(),
                                   [&](const Pool& p) { return p.concept_name == file.concept_name && p.suite == e.suite; });
            if (it == pools.end()) {
                it = pools.insert(pools.end(), Pool{file.concept_name, e.suite, file.dt_s, {}, {}, {}});
            }
            if (std::find(it->sources.begin(), it->sources.end(), file.path) == it->sources.end()) it->sources.push_back(file.path);
            it->episodes.push_back(&e);
            it->records.push_back(records[i]);
        }
    }
    return pools;
}

// The concept's metrics in the table's and figures' order: the level, its tail, the area (height)
// or the excess (speed).
std::vector<Metric> concept_metrics(bool height) {
    return height ? std::vector<Metric>{Metric::height_mean, Metric::height_p95, Metric::aat}
                  : std::vector<Metric>{Metric::speed_mean, Metric::sat};
}

const char* metric_title(Metric m) {
    switch (m) {
        case Metric::success: return "Success rate (%)";
        case Metric::height_mean: return "Height (m)";
        case Metric::height_p95: return "95th pct height (m)";
        case Metric::aat: return "AAT (m·s)";
        case Metric::speed_mean: return "Speed (cm/s)";
        case Metric::sat: return "SAT (cm/s)";
        default: return steer::metric_info(m).key;
    }
}

// Success in percent, other metrics as they are.
steer::Estimate shown(const steer::Estimate& e, Metric m) { return e.scaled(m == Metric::success ? 100.0 : 1.0); }

// Success in percent with one decimal: at 200 episodes one success is 0.5 points.
int digits(Metric m, bool height) { return m == Metric::success ? 1 : height ? 3 : 1; }

// The rows of the set itself (not its controls), over all tasks, unsteered first.
std::vector<const steer::SummaryRow*> set_rows(const std::vector<steer::SummaryRow>& rows) {
    std::vector<const steer::SummaryRow*> out;
    for (const steer::SummaryRow& r : rows)
        if (r.control < 0 && r.task < 0) out.push_back(&r);
    std::stable_partition(out.begin(), out.end(), [](const steer::SummaryRow* r) { return r->method == steer::kBaselineMethod; });
    return out;
}

SteeringTable table_of(const std::vector<const steer::SummaryRow*>& rows, bool height) {
    SteeringTable t;
    const std::vector<Metric> metrics = concept_metrics(height);
    t.columns = {"n"};
    for (Metric m : metrics) t.columns.push_back(metric_title(m));
    t.columns.push_back("SR (%)");
    t.columns.push_back(height ? "Δ height (m)" : "Δ speed (cm/s)");
    t.columns.push_back("Δ SR (pts)");
    t.columns.push_back("direction");
    for (const steer::SummaryRow* r : rows) {
        std::vector<std::string> row = {r->method, cat(r->metrics.episodes)};
        for (Metric m : metrics) row.push_back(steer::format_interval(r->metrics[m], digits(m, height)));
        row.push_back(steer::format_interval(shown(r->metrics[Metric::success], Metric::success), digits(Metric::success, height)));
        row.push_back(r->pairs ? steer::format_interval(r->paired[metrics[0]], digits(metrics[0], height), true) : "");
        row.push_back(r->pairs ? steer::format_interval(shown(r->paired[Metric::success], Metric::success), digits(Metric::success, height), true) : "");
        row.push_back(r->method == steer::kBaselineMethod ? "" : steer::steering_direction(*r));
        t.rows.push_back(std::move(row));
    }
    return t;
}

// A method's colour: its place among the methods, the same in every figure of the section.
int colour_of(const std::vector<const steer::SummaryRow*>& rows, const std::string& method) {
    for (size_t i = 0; i < rows.size(); ++i)
        if (rows[i]->method == method) return static_cast<int>(i);
    return -1;
}

// Per metric, every method's mean with its interval, unsteered's mean across as the reference.
void add_metric_figures(SteeringSection& out, const std::vector<const steer::SummaryRow*>& rows, bool height,
                        const std::string& dir, const std::string& tag) {
    std::vector<std::string> categories;
    for (const steer::SummaryRow* r : rows) categories.push_back(r->method);
    std::vector<Metric> metrics = concept_metrics(height);
    metrics.push_back(Metric::success);
    for (Metric m : metrics) {
        std::vector<CategoryMark> marks;
        double reference = NAN;
        for (size_t i = 0; i < rows.size(); ++i) {
            const steer::Estimate e = shown(rows[i]->metrics[m], m);
            marks.push_back({static_cast<int>(i), e.mean, e.ci.lo, e.ci.hi, static_cast<int>(i), false});
            if (rows[i]->method == steer::kBaselineMethod) reference = e.mean;
        }
        const std::string key = steer::metric_info(m).key;
        out.figures.push_back(figure_categories(dir, cat(tag, "-", key, ".png"), categories, marks, metric_title(m),
                                                cat(metric_title(m), " per method"), 0.0, m == Metric::success ? 100.0 : NAN,
                                                reference));
        out.captions.push_back(cat(metric_title(m), " per method: mean over the episodes with its 95% bootstrap interval",
                                   std::isnan(reference) ? "." : "; the dotted line is unsteered."));
    }
}

// Per step, the mean over the episodes still running and how many there are.
void running_mean(const std::vector<const std::vector<double>*>& traces, double dt, Series& mean, Series& count) {
    size_t longest = 0;
    for (const auto* t : traces) longest = std::max(longest, t->size());
    for (size_t i = 0; i < longest; ++i) {
        double sum = 0;
        int n = 0;
        for (const auto* t : traces)
            if (i < t->size()) sum += (*t)[i], ++n;
        mean.x.push_back(i * dt), mean.y.push_back(sum / n);
        count.x.push_back(i * dt), count.y.push_back(n);
    }
}

// The concept and alpha over time per method, with c*.
void add_trace_figures(SteeringSection& out, const Pool& pool, const std::vector<const steer::SummaryRow*>& rows,
                       const std::string& dir, const std::string& tag) {
    std::vector<Series> level, counts, alpha;
    double target_sum = 0;
    int targets = 0;
    for (const steer::SummaryRow* r : rows) {
        std::vector<const std::vector<double>*> q, a;
        for (const EvalEpisode* e : pool.episodes) {
            if (e->method != r->method || e->control >= 0) continue;
            const std::vector<double>& trace = pool.height() ? e->height_m : e->speed_cm_s;
            q.push_back(&trace);
            if (!e->alpha.empty()) a.push_back(&e->alpha);
            if (pool.height() && !e->height_m.empty()) target_sum += 2.0 * e->height_m[0], ++targets;
        }
        const int colour = colour_of(rows, r->method);
        Series m{r->method, {}, {}, colour}, n{cat(r->method, " (episodes)"), {}, {}, colour};
        running_mean(q, pool.dt, m, n);
        level.push_back(std::move(m));
        counts.push_back(std::move(n));
        if (!a.empty() && r->method != steer::kBaselineMethod) {
            Series am{r->method, {}, {}, colour}, an;
            running_mean(a, pool.dt, am, an);
            alpha.push_back(std::move(am));
        }
    }
    LineExtras extras;
    extras.y_from = 0;
    const double target = pool.height() ? (targets ? target_sum / targets : NAN) : 30.0;
    if (!std::isnan(target)) extras.references.push_back({pool.height() ? "c* (mean of 2·h0)" : "c* = 30 cm/s", {0}, {target}, 7});
    extras.right = std::move(counts);
    extras.right_label = "episodes running";
    const std::string unit = pool.height() ? "height (m)" : "speed (cm/s)";
    out.figures.push_back(figure_lines(dir, tag + "-trace.png", level, "time (s)", unit,
                                       cat(pool.concept_name, " over time, mean over the episodes still running"), extras));
    out.captions.push_back(cat("End-effector ", pool.concept_name, " over time per method, the mean over the episodes still "
                               "running (their number dashed, right axis); the dotted line is the target c*."));
    if (alpha.empty()) return;
    out.figures.push_back(figure_lines(dir, tag + "-alpha.png", alpha, "time (s)", "alpha", "steering coefficient over time"));
    out.captions.push_back("The steering coefficient α(t) per controller, the mean over the episodes still running.");
}

// α of a static method ("C=10"), or NaN.
double static_alpha(const std::string& method) {
    if (method.rfind("C=", 0) != 0) return NAN;
    char* end = nullptr;
    const double v = std::strtod(method.c_str() + 2, &end);
    return end && *end == '\0' ? v : NAN;
}

// The effect of a row on a metric: the paired difference from unsteered where there is one.
steer::Estimate effect(const steer::SummaryRow& r, Metric m) { return shown(r.pairs ? r.paired[m] : r.metrics[m], m); }

// With static runs at two alphas or more: the concept's effect and success against alpha, for the
// set and (where run) the median of its controls with their range.
void add_dose_response(SteeringSection& out, const std::vector<steer::SummaryRow>& all, bool height, const std::string& dir,
                       const std::string& tag) {
    std::vector<std::pair<double, const steer::SummaryRow*>> doses;
    for (const steer::SummaryRow& r : all)
        if (r.control < 0 && r.task < 0 && !std::isnan(static_alpha(r.method))) doses.push_back({static_alpha(r.method), &r});
    if (doses.size() < 2) return;
    std::sort(doses.begin(), doses.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    const bool paired = doses.front().second->pairs > 0;
    for (Metric m : {concept_metrics(height)[0], Metric::success}) {
        // The concept as its effect against unsteered; success as the rate itself, on 0-100%.
        const bool as_effect = paired && m != Metric::success;
        auto value = [&](const steer::SummaryRow& r) { return as_effect ? effect(r, m) : shown(r.metrics[m], m); };
        Series set{"the set", {}, {}, 0}, controls{"random sets", {}, {}, 7};
        controls.dashed = true;
        for (const auto& [alpha, row] : doses) {
            const steer::Estimate e = value(*row);
            set.x.push_back(alpha), set.y.push_back(e.mean), set.lo.push_back(e.ci.lo), set.hi.push_back(e.ci.hi);
            std::vector<double> null;
            for (const steer::SummaryRow& r : all)
                if (r.control >= 0 && r.task < 0 && r.suite == row->suite && r.method == row->method) null.push_back(value(r).mean);
            if (null.empty()) continue;
            std::sort(null.begin(), null.end());
            controls.x.push_back(alpha), controls.y.push_back(percentile_linear(null, 50));
            controls.lo.push_back(null.front()), controls.hi.push_back(null.back());
        }
        std::vector<Series> series = {set};
        if (!controls.x.empty()) series.push_back(controls);
        const std::string what = as_effect ? cat("Δ ", metric_title(m), " vs unsteered") : metric_title(m);
        LineExtras extras;
        if (m == Metric::success) extras.y_from = 0, extras.y_to = 100;
        if (as_effect) extras.references.push_back({"no effect", {0}, {0}, 6});
        out.figures.push_back(figure_lines(dir, cat(tag, "-dose-", steer::metric_info(m).key, ".png"), series, "alpha (static)",
                                           what, cat("dose-response: ", what), extras));
        out.captions.push_back(cat("Dose-response: ", what, " against the static α, the set with its 95% interval",
                                   controls.x.empty() ? "." : ", and the median of the random control sets with their range (dashed)."));
    }
}

// With control sets: each method's effect with the set against its controls' effects.
void add_null_figure(SteeringSection& out, const std::vector<steer::SummaryRow>& rows, bool height, const std::string& dir,
                     const std::string& tag) {
    const std::vector<steer::NullComparison> null = steer::compare_to_controls(rows);
    const Metric m = concept_metrics(height)[0];
    std::vector<std::string> categories, notes;
    std::vector<CategoryMark> marks;
    for (const steer::NullComparison& c : null) {
        if (c.metric != m) continue;
        const int k = static_cast<int>(categories.size());
        categories.push_back(c.method);
        steer::Estimate interval{c.set_effect, 0, {NAN, NAN}};
        for (const steer::SummaryRow& r : rows)
            if (r.control < 0 && r.task < 0 && r.suite == c.suite && r.method == c.method) interval = effect(r, m);
        marks.push_back({k, c.set_effect, interval.ci.lo, interval.ci.hi, k, false});
        for (double v : c.null_effects) marks.push_back({k, v, NAN, NAN, -1, true});
        char p[32];
        std::snprintf(p, sizeof p, "%.3f", c.p_upper);
        notes.push_back(cat(c.method, ": rank ", c.rank, " of ", c.null_effects.size() + 1, ", p = ", p));
    }
    if (categories.empty()) return;
    const bool paired = null.front().paired;
    const std::string what = paired ? cat("Δ ", metric_title(m), " vs unsteered") : metric_title(m);
    out.figures.push_back(figure_categories(dir, tag + "-controls.png", categories, marks, what, cat(what, ": the set and random sets"),
                                            NAN, NAN, paired ? 0.0 : NAN));
    std::string caption = cat(what, " of the set (coloured, with its 95% interval) and of random sets of its size and layers (grey), per method; ");
    for (size_t i = 0; i < notes.size(); ++i) caption += (i ? "; " : "") + notes[i];
    out.captions.push_back(caption + " (one-sided, upward: (1 + random sets at least as large) / (N + 1)).");
}

}  // namespace

std::vector<SteeringSection> steering_sections(const std::vector<steer::EvalFile>& evals, const std::string& dir,
                                               const std::string& tag) {
    std::vector<SteeringSection> out;
    const std::vector<Pool> pools = pools_of(evals);
    for (size_t p = 0; p < pools.size(); ++p) {
        const Pool& pool = pools[p];
        SteeringSection& sec = out.emplace_back();
        sec.concept_name = pool.concept_name;
        sec.suite = pool.suite;
        sec.sources = pool.sources;
        const std::vector<steer::SummaryRow> rows = steer::summarize_episodes(pool.records, false);
        const std::vector<const steer::SummaryRow*> methods = set_rows(rows);
        sec.table = table_of(methods, pool.height());
        const std::string prefix = cat(tag, p + 1);
        add_metric_figures(sec, methods, pool.height(), dir, prefix);
        add_trace_figures(sec, pool, methods, dir, prefix);
        add_dose_response(sec, rows, pool.height(), dir, prefix);
        add_null_figure(sec, rows, pool.height(), dir, prefix);
    }
    return out;
}

}  // namespace interp::reports
