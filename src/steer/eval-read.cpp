#include "src/steer/eval-read.h"

#include <algorithm>
#include <cmath>

#include "src/core/error.h"
#include "src/core/json-fields.h"
#include "src/core/json-file.h"

namespace interp::steer {

namespace {

using Json = nlohmann::ordered_json;

EvalEpisode episode(const JsonFields& f, bool height) {
    EvalEpisode e;
    e.suite = f.text("suite");
    e.method = f.text("method");
    e.success = f.flag("success");
    e.task_name = f.text("task_name", "");
    e.task = f.integer("task", 0, 1 << 20, -1);
    e.control = static_cast<int>(f.integer("control", 0, 1 << 20, -1));
    if (f.has("seed")) {
        const int64_t seed = f.count("seed");
        e.seed = static_cast<uint64_t>(seed);
    }
    const JsonFields trace = f.object("trace");
    e.height_m = trace.numbers("height_m", -kEvalHeightBoundM, kEvalHeightBoundM, height);
    e.speed_cm_s = trace.numbers("speed_cm_s", 0, kEvalSpeedBoundCmS, !height);
    e.alpha = trace.numbers("alpha", -kEvalAlphaBound, kEvalAlphaBound, false);
    if ((height ? e.height_m : e.speed_cm_s).empty()) trace.wrong(trace.name(height ? "height_m" : "speed_cm_s"), "empty");
    const size_t steps = std::max(e.height_m.size(), e.speed_cm_s.size());
    auto xyz = [&](const char* key, double bound, bool per_step) {
        std::vector<double> out;
        trace.each(key, false, [&](const Json& j, const std::string& at) {
            if (!j.is_array() || j.size() != 3) trace.wrong(at, "expected [x, y, z]");
            for (size_t k = 0; k < 3; ++k) out.push_back(trace.as_number(j[k], cat(at, "[", k, "]"), -bound, bound));
        });
        if (per_step && !out.empty() && out.size() != 3 * steps)
            trace.wrong(trace.name(key), cat(out.size() / 3, " steps, but the trace has ", steps));
        return out;
    };
    e.position_m = xyz("position_m", kEvalHeightBoundM, true);
    e.command_m = xyz("command_m", kEvalHeightBoundM, true);
    e.hook_effect_m = xyz("hook_effect_m", kEvalHeightBoundM, false);
    if (e.hook_effect_m.size() > 3 * steps) trace.wrong(trace.name("hook_effect_m"), "more rows than the trace has steps");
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
    const bool height = out.concept_name == "height";
    f.each("episodes", true, [&](const Json& j, const std::string& at) { out.episodes.push_back(episode(JsonFields(j, path, at), height)); });
    if (out.episodes.empty()) f.wrong("episodes", "expected a non-empty list");
    out.document = std::move(document);
    return out;
}

std::vector<EpisodeRecord> episode_records(const EvalFile& file) {
    std::vector<EpisodeRecord> out;
    for (const EvalEpisode& e : file.episodes) {
        EpisodeMetrics m = episode_metrics(e.height_m, e.speed_cm_s, e.success, file.dt_s, file.height_threshold_m);
        add_axis_metrics(m, e.position_m, e.command_m, e.hook_effect_m);
        out.push_back({e.suite, e.method, e.task_name, e.control, e.task, e.seed, m});
    }
    return out;
}

namespace {

std::vector<model::NeuronId> neuron_list(const JsonFields& f, const char* key) {
    std::vector<model::NeuronId> out;
    f.each(key, true, [&](const Json& j, const std::string& at) {
        if (!j.is_array() || j.size() != 2) f.wrong(at, "expected [layer, index]");
        out.push_back({f.as_integer(j[0], at + "[0]"), f.as_integer(j[1], at + "[1]")});
    });
    return out;
}

}  // namespace

EvalInfo eval_info(const EvalFile& file) {
    const JsonFields f(file.document, file.path, "");
    EvalInfo info;
    const JsonFields policy = f.object("policy");
    info.policy_folder = policy.text("folder");
    info.policy_fingerprint = policy.text("fingerprint");
    info.openvla.unnorm_key = policy.text("unnorm_key", "");
    info.openvla.center_crop = policy.flag("center_crop", false);
    const std::string activations = policy.text("activations", "f32");
    const auto parsed = model::activations_from_name(activations);
    if (!parsed) fail(file.path, ": policy.activations is '", activations, "', not f32 or bf16");
    info.openvla.activations = *parsed;
    info.suite_file = f.text("suite_file", "");
    f.each("sets", true, [&](const Json& j, const std::string& at) {
        const JsonFields s(j, file.path, at);
        const auto quantity = concept_from_name(s.text("concept"));
        if (!quantity) s.wrong(s.name("concept"), "expected \"height\" or \"speed\"");
        info.sets.push_back({*quantity, s.text("path", ""), neuron_list(s, "neurons")});
    });
    if (info.sets.empty()) f.wrong("sets", "expected a non-empty list");
    if (f.has("controls")) {
        const JsonFields c = f.object("controls");
        info.controls_seed = static_cast<uint64_t>(c.count("seed"));
        c.each("sets", true, [&](const Json& j, const std::string& at) {
            if (!j.is_array()) c.wrong(at, "expected a list of [layer, index]");
            std::vector<model::NeuronId> ids;
            for (size_t i = 0; i < j.size(); ++i) {
                const std::string where = cat(at, "[", i, "]");
                if (!j[i].is_array() || j[i].size() != 2) c.wrong(where, "expected [layer, index]");
                ids.push_back({c.as_integer(j[i][0], where + "[0]"), c.as_integer(j[i][1], where + "[1]")});
            }
            info.controls.push_back(std::move(ids));
        });
    }
    if (!f.has("methods"))
        fail(file.path, ": records no controllers ('methods'): it was written before interp recorded them; run interp eval again");
    f.each("methods", true, [&](const Json& j, const std::string& at) {
        const JsonFields m(j, file.path, at);
        MethodSpec spec{m.text("method"), {}};
        m.each("controllers", true, [&](const Json& c, const std::string& where) {
            spec.controllers.push_back(controller_spec_from_json(c, file.path, where));
        });
        if (spec.controllers.size() != info.sets.size())
            m.wrong(m.name("controllers"), cat(spec.controllers.size(), " controllers for ", info.sets.size(), " sets"));
        info.methods.push_back(std::move(spec));
    });
    info.hook_effect = f.flag("hook_effect", false);
    return info;
}

EvalFile eval_read(const std::string& path) { return eval_from_json(json_read_file_ordered(path), path); }

}  // namespace interp::steer
