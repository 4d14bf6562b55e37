#include "src/steer/evidence-read.h"

#include <cmath>

#include "src/core/error.h"
#include "src/core/json-fields.h"
#include "src/core/json-file.h"
#include "src/sim/suite.h"

namespace interp::steer {

using Json = nlohmann::ordered_json;

int Evidence::find(const model::NeuronId& id) const {
    for (size_t i = 0; i < neurons.size(); ++i)
        if (neurons[i].id == id) return static_cast<int>(i);
    return -1;
}

Evidence evidence_read(const std::string& path) {
    const Json doc = json_read_file_ordered(path);
    const JsonFields f(doc, path, "");
    const std::string schema = f.has("schema") && f.need("schema").is_string() ? f.text("schema") : "";
    if (schema != "interp.evidence/1") fail(path, ": not activation evidence (schema '", schema, "', expected interp.evidence/1)");
    Evidence e;
    e.path = path;
    e.provenance = provenance_of(doc);
    e.text = f.text("kind", "policy") == "text";
    const JsonFields source = f.object(e.text ? "model" : "policy");
    e.fingerprint = source.text("fingerprint");
    if (!e.text && source.has("openvla")) {
        const JsonFields o = source.object("openvla");
        vla::OpenVlaOptions options;
        options.unnorm_key = o.text("unnorm_key", "");
        options.center_crop = o.flag("center_crop", false);
        const std::string activations = o.text("activations", "f32");
        const auto a = model::activations_from_name(activations);
        if (!a) o.wrong(o.name("activations"), cat("'", activations, "' is not f32 or bf16"));
        options.activations = *a;
        e.openvla = options;
    }
    e.suite = e.text ? "" : f.text("suite");
    e.suite_file = e.text ? "" : f.text("suite_file", "");
    if (!e.text && e.suite_file.empty() && !sim::Suite::is_shipped(e.suite))
        f.wrong(f.name("suite"), cat("'", e.suite, "' is not a shipped suite (spatial, object, goal, long) and no suite_file is given"));
    auto words = [&](const JsonFields& at, const Json& j, const std::string& where) {
        if (!j.is_array()) at.wrong(where, "expected a list of words");
        std::vector<std::string> out;
        for (size_t i = 0; i < j.size(); ++i) out.push_back(at.as_text(j[i], cat(where, "[", i, "]")));
        return out;
    };
    f.each("episodes", !e.text, [&](const Json& j, const std::string& at) {
        const JsonFields ep(j, path, at);
        EvidenceEpisode out;
        out.task_name = ep.text("task_name");
        out.instruction = ep.text("instruction", "");
        out.seed = static_cast<uint64_t>(ep.count("seed"));
        out.success = ep.flag("success", false);
        out.first_step = static_cast<size_t>(ep.integer("first_step", 0, 1 << 20, 0));
        out.height_m = ep.numbers("height_m", -1e2, 1e2, true);
        out.speed_cm_s = ep.numbers("speed_cm_s", 0, 1e4, true);
        const size_t steps = out.height_m.size();
        ep.each("phrase", true, [&](const Json& p, const std::string& where) { out.phrase.push_back(words(ep, p, where)); });
        ep.each("command_m", true, [&](const Json& c, const std::string& where) {
            if (!c.is_array() || c.size() != 3) ep.wrong(where, "expected [dx, dy, dz]");
            out.command_m.push_back({ep.as_number(c[0], where + "[0]", -1e2, 1e2), ep.as_number(c[1], where + "[1]", -1e2, 1e2),
                                     ep.as_number(c[2], where + "[2]", -1e2, 1e2)});
        });
        ep.each("activations", true, [&](const Json& a, const std::string& where) {
            if (!a.is_array()) ep.wrong(where, "expected a list of activations");
            std::vector<double> row;
            for (size_t i = 0; i < a.size(); ++i) row.push_back(ep.as_number(a[i], cat(where, "[", i, "]"), -kAnyFinite, kAnyFinite));
            out.activations.push_back(std::move(row));
        });
        if (out.speed_cm_s.size() != steps || out.phrase.size() != steps || out.command_m.size() != steps || out.activations.size() != steps)
            ep.wrong(at, cat("its series have different lengths (", steps, " heights)"));
        e.episodes.push_back(std::move(out));
    });
    f.each("neurons", true, [&](const Json& j, const std::string& at) {
        const JsonFields n(j, path, at);
        NeuronEvidence out;
        out.id = {n.integer("layer", 0, 1 << 16), n.integer("index", 0, 1 << 24)};
        out.word = n.text("word", "");
        out.mean = n.number("mean", -kAnyFinite, kAnyFinite);
        out.std = n.number("std", 0, kAnyFinite);
        out.min = n.number("min", -kAnyFinite, kAnyFinite);
        out.max = n.number("max", out.min, kAnyFinite);
        const JsonFields h = n.object("histogram");
        out.edges = h.numbers("edges", -kAnyFinite, kAnyFinite, true);
        h.each("counts", true, [&](const Json& c, const std::string& where) {
            const int64_t count = h.as_integer(c, where);
            if (count < 0) h.wrong(where, cat("expected a count of steps, got ", count));
            out.counts.push_back(count);
        });
        if (out.edges.size() != out.counts.size() + 1) h.wrong(h.name("edges"), "expected one more edge than counts");
        n.each("top_contexts", false, [&](const Json& x, const std::string& where) {
            const JsonFields t(x, path, where);
            out.top_contexts.push_back({static_cast<size_t>(t.count("line")), static_cast<size_t>(t.count("position")), t.text("piece"),
                                        t.text("context"), t.number("activation", -kAnyFinite, kAnyFinite)});
        });
        if (e.text) {
            e.neurons.push_back(std::move(out));
            return;
        }
        const JsonFields c = n.object("correlation");
        for (size_t k = 0; k < kEvidenceCorrelations.size(); ++k) out.correlation[k] = c.number_or_null(kEvidenceCorrelations[k], -1.000001, 1.000001);
        if (n.has("axis")) {
            const std::string axis = n.text("axis");
            if (axis != "x" && axis != "y" && axis != "z") n.wrong(n.name("axis"), "expected \"x\", \"y\" or \"z\"");
            out.axis = axis[0] - 'x';
            out.axis_sign = n.number("axis_sign", -1, 1);
            out.axis_correlation = n.number_or_null("axis_correlation", -1.000001, 1.000001);
        }
        n.each("top_steps", false, [&](const Json& s, const std::string& where) {
            const JsonFields t(s, path, where);
            EvidenceStep step;
            step.episode = static_cast<size_t>(t.count("episode"));
            step.step = static_cast<size_t>(t.count("step"));
            if (step.episode >= e.episodes.size() || !e.episodes[step.episode].has_step(step.step))
                t.wrong(where, "names a step the file's episodes do not have");
            step.activation = t.number("activation", -kAnyFinite, kAnyFinite);
            step.phrase = words(t, t.need("phrase"), t.name("phrase"));
            step.task = t.text("task", "");
            out.top_steps.push_back(std::move(step));
        });
        e.neurons.push_back(std::move(out));
    });
    for (const EvidenceEpisode& ep : e.episodes)
        for (size_t s = 0; s < ep.activations.size(); ++s)
            if (ep.activations[s].size() != e.neurons.size())
                fail(path, ": an episode's step has ", ep.activations[s].size(), " activations for ", e.neurons.size(), " neurons");
    return e;
}

std::optional<bool> moves_with_word(const NeuronEvidence& n) {
    if (n.axis < 0 || std::isnan(n.axis_correlation)) return std::nullopt;
    return n.axis_correlation >= kMovesWithWord;
}

}  // namespace interp::steer
