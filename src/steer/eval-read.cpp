#include "src/steer/eval-read.h"

#include "src/core/error.h"
#include "src/core/json-fields.h"
#include "src/core/json-file.h"

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

MeanStd mean_std(const JsonFields& f, const std::string& key, double bound) {
    return {f.number(key.c_str(), -bound, bound, 0.0), f.number((key + "_std").c_str(), 0, bound, 0.0)};
}

EvalSummaryRow summary_row(const JsonFields& f) {
    EvalSummaryRow row;
    row.suite = f.text("suite");
    row.method = f.text("method");
    MetricsSummary& m = row.metrics;
    m.episodes = static_cast<int>(f.integer("episodes", 0, 1 << 30, 0));
    m.success_rate = f.number("success_rate", 0, 1);
    m.height_mean = mean_std(f, "height_mean", kEvalHeightBoundM);
    m.height_p95 = mean_std(f, "height_p95", kEvalHeightBoundM);
    m.aat = mean_std(f, "aat", kAnyFinite);
    m.speed_mean = mean_std(f, "speed_mean", kEvalSpeedBoundCmS);
    m.sat = mean_std(f, "sat", kEvalSpeedBoundCmS);
    return row;
}

EvalEpisode episode(const JsonFields& f, bool height) {
    EvalEpisode e;
    e.suite = f.text("suite");
    e.method = f.text("method");
    e.success = f.flag("success");
    e.task_name = f.text("task_name", "");
    e.task = f.integer("task", 0, 1 << 20, -1);
    if (f.has("seed")) {
        const int64_t seed = f.count("seed");
        e.seed = static_cast<uint64_t>(seed);
    }
    const JsonFields trace = f.object("trace");
    e.height_m = trace.numbers("height_m", -kEvalHeightBoundM, kEvalHeightBoundM, height);
    e.speed_cm_s = trace.numbers("speed_cm_s", 0, kEvalSpeedBoundCmS, !height);
    e.alpha = trace.numbers("alpha", -kEvalAlphaBound, kEvalAlphaBound, false);
    if ((height ? e.height_m : e.speed_cm_s).empty()) trace.wrong(trace.name(height ? "height_m" : "speed_cm_s"), "empty");
    return e;
}

}  // namespace

EvalFile eval_from_json(Json document, const std::string& path) {
    const JsonFields f(document, path, "");
    const std::string schema = f.has("schema") && f.need("schema").is_string() ? f.text("schema") : "";
    if (schema != "interp.eval/1") fail(path, ": not evaluation results (schema '", schema, "', expected interp.eval/1)");
    EvalFile out;
    out.path = path;
    out.concept_name = f.text("concept");
    if (out.concept_name != "height" && out.concept_name != "speed") f.wrong("concept", "expected \"height\" or \"speed\"");
    out.dt_s = f.number("dt_s", 1e-6, 60, out.dt_s);
    out.height_threshold_m = f.number("height_threshold_m", -kEvalHeightBoundM, kEvalHeightBoundM, out.height_threshold_m);
    f.each("summary", false, [&](const Json& j, const std::string& at) { out.summary.push_back(summary_row(JsonFields(j, path, at))); });
    const bool height = out.concept_name == "height";
    f.each("episodes", true, [&](const Json& j, const std::string& at) { out.episodes.push_back(episode(JsonFields(j, path, at), height)); });
    if (out.episodes.empty()) f.wrong("episodes", "expected a non-empty list");
    out.document = std::move(document);
    return out;
}

EvalFile eval_read(const std::string& path) { return eval_from_json(json_read_file_ordered(path), path); }

}  // namespace interp::steer
