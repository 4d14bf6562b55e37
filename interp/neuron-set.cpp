#include "interp/neuron-set.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <utility>

#include "core/error.h"
#include "core/json-file.h"

namespace interp {

namespace {

nlohmann::ordered_json model_json(const Checkpoint& ck) {
    const LlamaConfig& c = ck.config();
    return {{"fingerprint", ck.fingerprint()}, {"dir", ck.dir()},     {"layers", c.n_layers},
            {"d_model", c.d_model},            {"d_ff", c.d_ff},      {"vocab_rows", c.vocab_size}};
}

std::string neuron_name(int64_t layer, int64_t index) { return cat(layer, ":", index); }

std::string fixed3(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return buf;
}

}  // namespace

nlohmann::ordered_json candidates_json(const MatchResult& m, const Checkpoint& ck, const ProjectionCache& cache) {
    nlohmann::ordered_json queries = nlohmann::ordered_json::array();
    for (const auto& q : m.queries)
        queries.push_back({{"word", q.word}, {"pieces", q.pieces}, {"ids", q.ids}, {"split", q.split}});
    nlohmann::ordered_json neurons = nlohmann::ordered_json::array();
    std::map<int64_t, int64_t> histogram;
    int rank = 0;
    for (const auto& c : m.candidates) {
        nlohmann::ordered_json cosines = nlohmann::ordered_json::object();
        for (size_t q = 0; q < m.queries.size(); ++q) {
            const std::string key = m.queries[q].pieces.size() == 1 ? m.queries[q].pieces[0] : m.queries[q].word;
            cosines[key] = c.cosines[q];
        }
        nlohmann::ordered_json top = nlohmann::ordered_json::array();
        for (const auto& t : c.top_tokens)
            top.push_back({{"id", t.id}, {"piece", t.piece}, {"p", t.prob}, {"on_concept", t.on_concept}});
        neurons.push_back({{"rank", ++rank},
                           {"layer", c.layer},
                           {"index", c.index},
                           {"flat", c.flat},
                           {"matched_token", c.matched_word},
                           {"cosine", c.cosine},
                           {"cosines", cosines},
                           {"purity", c.purity},
                           {"suggested", c.suggest_keep ? "keep" : "reject"},
                           {"top_tokens", top}});
        ++histogram[c.layer];
    }
    nlohmann::ordered_json layers = nlohmann::ordered_json::object();
    for (const auto& [layer, count] : histogram) layers[std::to_string(layer)] = count;
    return {{"schema", "interp.candidates/1"},
            {"model", model_json(ck)},
            {"cache", {{"path", cache.path()}, {"layer_begin", cache.layer_begin()}, {"layer_end", cache.layer_end()}, {"k", cache.k()}}},
            {"concept", {{"name", m.subject.name}, {"description", m.subject.description}, {"words", m.subject.words},
                         {"source", m.subject.source}, {"queries", queries}}},
            {"parameters", {{"k", m.params.k}, {"search", "exact"}, {"token_cosine", m.params.token_cosine},
                            {"keep_purity", m.params.keep_purity}, {"keep_cosine", m.params.keep_cosine}}},
            {"layer_histogram", layers},
            {"neurons", neurons}};
}

std::vector<Decision> decisions_load(const std::string& path) {
    const nlohmann::json j = json_read_file(path);
    if (!j.is_array()) fail(path, ": not a JSON list of decisions ([{\"layer\": 17, \"index\": 3, \"decision\": \"reject\", \"reason\": \"...\"}])");
    std::vector<Decision> out;
    std::map<std::pair<int64_t, int64_t>, size_t> seen;
    for (size_t i = 0; i < j.size(); ++i) {
        const std::string where = cat(path, ": entry ", i + 1);
        Decision d;
        d.layer = json_get_int(j[i], "layer", where);
        d.index = json_get_int(j[i], "index", where);
        const std::string verdict = json_get_string(j[i], "decision", where);
        if (verdict != "keep" && verdict != "reject")
            fail(where, ": decision '", verdict, "' must be \"keep\" or \"reject\"");
        d.keep = verdict == "keep";
        if (j[i].contains("reason")) d.reason = json_get_string(j[i], "reason", where);
        auto [it, inserted] = seen.emplace(std::make_pair(d.layer, d.index), i + 1);
        if (!inserted) fail(where, ": neuron ", neuron_name(d.layer, d.index), " already decided in entry ", it->second);
        out.push_back(std::move(d));
    }
    return out;
}

void check_neuron_file(const nlohmann::json& j, const std::string& path, const std::string& schema) {
    if (!j.is_object() || !j.contains("schema") || !j["schema"].is_string())
        fail(path, ": not an interp file (no 'schema')");
    if (j["schema"] != schema) fail(path, ": schema '", j["schema"].get<std::string>(), "', expected '", schema, "'");
    if (!j.contains("model") || !j["model"].is_object()) fail(path, ": no 'model' object");
    json_get_string(j["model"], "fingerprint", path + ": model");
    if (!j.contains("neurons") || !j["neurons"].is_array()) fail(path, ": no 'neurons' list");
    for (size_t i = 0; i < j["neurons"].size(); ++i) {
        const std::string where = cat(path, ": neurons[", i, "]");
        const auto& n = j["neurons"][i];
        const int64_t layer = json_get_int(n, "layer", where), index = json_get_int(n, "index", where);
        if (layer < 0 || index < 0) fail(where, ": layer and index must be non-negative");
        json_get_number(n, "cosine", where);
    }
}

void check_neurons_fit(const nlohmann::json& j, const std::string& path, const Checkpoint& ck) {
    const std::string fingerprint = j["model"]["fingerprint"].get<std::string>();
    if (fingerprint != ck.fingerprint())
        fail(path, ": made for another model (fingerprint ", fingerprint, "; ", ck.dir(), " is ", ck.fingerprint(), ")");
    for (const auto& n : j["neurons"]) {
        const int64_t layer = n["layer"].get<int64_t>(), index = n["index"].get<int64_t>();
        if (layer >= ck.config().n_layers || index >= ck.config().d_ff)
            fail(path, ": neuron ", neuron_name(layer, index), " does not exist in ", ck.dir(), " (", ck.config().n_layers,
                 " layers of ", ck.config().d_ff, " neurons)");
    }
}

nlohmann::ordered_json filter_candidates(const nlohmann::json& cand, const std::string& path,
                                         const std::vector<Decision>& decisions, const FilterParams& p) {
    check_neuron_file(cand, path, "interp.candidates/1");
    if (p.keep < 1) fail("filter: --keep must be at least 1");
    std::map<std::pair<int64_t, int64_t>, const Decision*> by_neuron;
    for (const auto& d : decisions) by_neuron[{d.layer, d.index}] = &d;
    for (const auto& d : decisions) {
        bool found = false;
        for (const auto& n : cand["neurons"]) found = found || (n["layer"] == d.layer && n["index"] == d.index);
        if (!found)
            fail(p.decisions_path, ": neuron ", neuron_name(d.layer, d.index), " is not among the candidates in ", path);
    }
    if (decisions.empty() && !p.automatic) fail("filter: give --decisions FILE, --auto, or both");

    nlohmann::ordered_json considered = nlohmann::ordered_json::array(), kept = nlohmann::ordered_json::array();
    int64_t accepted = 0, undecided = 0;
    for (const auto& n : cand["neurons"]) {  // already ranked by cosine, best first
        nlohmann::ordered_json entry = n;
        auto it = by_neuron.find({n["layer"].get<int64_t>(), n["index"].get<int64_t>()});
        std::string decision, reason, by;
        if (it != by_neuron.end()) {
            decision = it->second->keep ? "keep" : "reject";
            reason = it->second->reason;
            by = "person";
        } else if (p.automatic) {
            const bool keep = n.value("suggested", "reject") == "keep";
            const auto& mp = cand.value("parameters", nlohmann::json::object());
            decision = keep ? "keep" : "reject";
            reason = cat("automatic: purity ", fixed3(n.value("purity", 0.0)), ", cosine ", fixed3(n.value("cosine", 0.0)),
                         keep ? " (both at or above" : " (keeping needs", " purity ", mp.value("keep_purity", 0.0),
                         " and cosine ", mp.value("keep_cosine", 0.0), ")");
            by = "auto";
        } else {
            decision = "undecided";
            by = "nobody";
            ++undecided;
        }
        entry["decision"] = decision;
        entry["reason"] = reason;
        entry["decided_by"] = by;
        if (decision == "keep" && accepted < p.keep) {
            ++accepted;
            kept.push_back(entry);
            entry["in_set"] = true;
        } else {
            entry["in_set"] = false;
        }
        considered.push_back(entry);
    }
    nlohmann::ordered_json manual = nlohmann::ordered_json::array();
    for (const auto& d : decisions)
        manual.push_back({{"layer", d.layer}, {"index", d.index}, {"decision", d.keep ? "keep" : "reject"}, {"reason", d.reason}});
    return {{"schema", "interp.neuron_set/1"},
            {"model", cand["model"]},
            {"concept", cand.value("concept", nlohmann::json::object())},
            {"source", {{"candidates", path}, {"decisions", p.decisions_path}}},
            {"parameters", {{"keep", p.keep}, {"automatic", p.automatic}, {"match", cand.value("parameters", nlohmann::json::object())}}},
            {"summary", {{"candidates", considered.size()}, {"in_set", accepted}, {"undecided", undecided}}},
            {"neurons", kept},
            {"considered", considered},
            {"manual_decisions", manual}};
}

}  // namespace interp
