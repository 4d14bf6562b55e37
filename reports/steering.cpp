#include "reports/steering.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/error.h"
#include "core/json-file.h"

namespace interp {

namespace {

struct Episode {
    std::string suite, method;
    bool success = false;
    std::vector<double> height, speed, alpha;
};

std::vector<double> numbers(const nlohmann::json& trace, const char* key, const std::string& where) {
    if (!trace.contains(key)) return {};
    if (!trace[key].is_array()) fail(where, ": trace '", key, "' must be a list of numbers");
    std::vector<double> v;
    for (const auto& x : trace[key]) {
        if (!x.is_number()) fail(where, ": trace '", key, "' must be a list of numbers");
        v.push_back(x.get<double>());
    }
    return v;
}

double mean(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / v.size();
}

double percentile95(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const double pos = 0.95 * (v.size() - 1);
    const size_t i = static_cast<size_t>(pos);
    return i + 1 < v.size() ? v[i] + (pos - i) * (v[i + 1] - v[i]) : v[i];
}

std::string mean_std(const std::vector<double>& v, int digits) {
    const double m = mean(v);
    double var = 0;
    for (double x : v) var += (x - m) * (x - m);
    const double sd = v.size() > 1 ? std::sqrt(var / (v.size() - 1)) : 0.0;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f ± %.*f", digits, m, digits, sd);
    return buf;
}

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

}  // namespace

SteeringSection steering_section(const nlohmann::json& eval, const std::string& path, const std::string& dir,
                                 const std::string& tag) {
    // A field of another type reads as absent here, so the checks below name it.
    auto text = [&](const char* key) {
        return eval.is_object() && eval.contains(key) && eval[key].is_string() ? eval[key].get<std::string>() : "";
    };
    if (text("schema") != "interp.eval/1")
        fail(path, ": not evaluation results (schema '", text("schema"), "', expected interp.eval/1)");
    SteeringSection out;
    out.source = path;
    out.concept_name = text("concept");
    if (out.concept_name != "height" && out.concept_name != "speed")
        fail(path, ": 'concept' must be \"height\" or \"speed\"");
    const bool height = out.concept_name == "height";
    const double dt = eval.contains("dt_s") ? json_get_number(eval, "dt_s", path) : 0.05,
                 threshold = eval.contains("height_threshold_m") ? json_get_number(eval, "height_threshold_m", path) : 0.0;
    if (!eval.contains("episodes") || !eval["episodes"].is_array() || eval["episodes"].empty())
        fail(path, ": 'episodes' must be a non-empty list");

    std::vector<Episode> episodes;
    for (size_t i = 0; i < eval["episodes"].size(); ++i) {
        const auto& e = eval["episodes"][i];
        const std::string where = cat(path, ": episodes[", i, "]");
        if (!e.is_object() || !e.contains("method") || !e.contains("suite") || !e.contains("success") || !e.contains("trace"))
            fail(where, ": needs 'suite', 'method', 'success' and 'trace'");
        Episode ep;
        ep.suite = json_get_string(e, "suite", where);
        ep.method = json_get_string(e, "method", where);
        ep.success = json_get_bool(e, "success", where);
        ep.height = numbers(e["trace"], "height_m", where);
        ep.speed = numbers(e["trace"], "speed_cm_s", where);
        ep.alpha = numbers(e["trace"], "alpha", where);
        if ((height ? ep.height : ep.speed).empty())
            fail(where, ": trace '", height ? "height_m" : "speed_cm_s", "' is missing or empty");
        episodes.push_back(std::move(ep));
    }

    // Methods and suites in order of first appearance.
    std::vector<std::string> methods, suites;
    for (const auto& e : episodes) {
        if (std::find(methods.begin(), methods.end(), e.method) == methods.end()) methods.push_back(e.method);
        if (std::find(suites.begin(), suites.end(), e.suite) == suites.end()) suites.push_back(e.suite);
    }
    for (const auto& suite : suites) {
        SteeringTable t;
        t.suite = suite;
        t.columns = height ? std::vector<std::string>{"Height (m)", "95th pct (m)", "AAT (m·s)", "SR (%)"}
                           : std::vector<std::string>{"Speed (cm/s)", "SAT (cm/s)", "SR (%)"};
        for (const auto& method : methods) {
            std::vector<double> a, b, c, sr;
            for (const auto& e : episodes) {
                if (e.suite != suite || e.method != method) continue;
                if (height) {
                    a.push_back(mean(e.height));
                    b.push_back(percentile95(e.height));
                    double area = 0;
                    for (double h : e.height) area += std::max(0.0, h - threshold) * dt;
                    c.push_back(area);
                } else {
                    a.push_back(mean(e.speed));
                    std::vector<double> above;
                    for (double s : e.speed)
                        if (s > 20.0) above.push_back(s - 20.0);
                    b.push_back(mean(above));
                }
                sr.push_back(e.success ? 100.0 : 0.0);
            }
            if (sr.empty()) continue;
            std::vector<std::string> row = {method, mean_std(a, height ? 3 : 1), mean_std(b, height ? 3 : 1)};
            if (height) row.push_back(mean_std(c, 3));
            row.push_back(mean_std(sr, 0));
            t.rows.push_back(row);
        }
        out.tables.push_back(std::move(t));
    }

    // Figures over all suites: the steered quantity and alpha over time, success against the quantity.
    std::vector<Series> quantity, alpha, tradeoff;
    for (size_t m = 0; m < methods.size(); ++m) {
        const std::string& method = methods[m];
        std::vector<const std::vector<double>*> q, a;
        double succ = 0, level = 0, n = 0;
        for (const auto& e : episodes) {
            if (e.method != method) continue;
            q.push_back(height ? &e.height : &e.speed);
            if (!e.alpha.empty()) a.push_back(&e.alpha);
            succ += e.success, level += mean(height ? e.height : e.speed), ++n;
        }
        auto with_time = [&](std::vector<double> y) {
            Series s{method, {}, std::move(y), static_cast<int>(m)};
            for (size_t i = 0; i < s.y.size(); ++i) s.x.push_back(i * dt);
            return s;
        };
        quantity.push_back(with_time(mean_trace(q)));
        if (a.size() == q.size()) alpha.push_back(with_time(mean_trace(a)));
        tradeoff.push_back({method, {level / n}, {succ / n}, static_cast<int>(m)});
    }
    const std::string unit = height ? "height (m)" : "speed (cm/s)";
    out.figures.push_back(figure_lines(dir, tag + "-trace.png", quantity, "time (s)", unit,
                                       cat(out.concept_name, " over time, mean across episodes")));
    out.captions.push_back(cat("End-effector ", out.concept_name, " over time per method (mean across episodes)."));
    if (!alpha.empty()) {
        out.figures.push_back(figure_lines(dir, tag + "-alpha.png", alpha, "time (s)", "alpha", "steering coefficient over time"));
        out.captions.push_back("The steering coefficient α(t) per controller (mean across episodes).");
    }
    out.figures.push_back(figure_points(dir, tag + "-tradeoff.png", tradeoff, cat("mean ", unit), "success rate",
                                        "success against steering"));
    out.captions.push_back(cat("Success rate against the mean ", out.concept_name, " reached, one point per method."));
    return out;
}

}  // namespace interp
