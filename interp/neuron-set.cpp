#include "interp/neuron-set.h"

#include <limits>
#include <map>
#include <tuple>

#include "src/core/error.h"
#include "src/core/json-fields.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"

namespace interp {

using Json = nlohmann::ordered_json;

namespace {

using Fields = JsonFields;

// The ranges of the numbers a neuron file holds: cosines are within [-1, 1] up to the float
// rounding of the dot product that made them; purities and probabilities are fractions.
constexpr double kCosineBound = 1.001;

void check_schema(const Json& j, const std::string& path, const std::string& schema) {
    if (!j.is_object() || !j.contains("schema")) fail(path, ": not an interp file (no 'schema')");
    const Fields f(j, path, "");
    const std::string found = f.text("schema");
    if (found == "interp.candidates/1" && schema == "interp.neuron_set/1")
        fail(path, ": a candidates file, not a neuron set: interp filter (or the workbench's export) makes a set of it");
    if (found != schema) fail(path, ": schema '", found, "', expected '", schema, "'");
}

Verdict verdict_from(const Fields& f, const char* key) {
    const std::string v = f.text(key, "undecided");
    if (v == "keep") return Verdict::keep;
    if (v == "reject") return Verdict::reject;
    if (v == "undecided") return Verdict::undecided;
    f.wrong(f.name(key), cat("'", v, "' must be \"keep\", \"reject\" or \"undecided\""));
}

// ---- reading ----

ModelInfo model_read(const Fields& file) {
    const Fields f = file.object("model");
    ModelInfo m;
    m.fingerprint = f.text("fingerprint");
    m.source_fingerprint = f.text("source_fingerprint", "");
    m.dir = f.text("dir", "");
    m.layers = f.integer("layers", 0);
    m.d_model = f.integer("d_model", 0);
    m.d_ff = f.integer("d_ff", 0);
    m.vocab_rows = f.integer("vocab_rows", 0);
    return m;
}

void concept_read(const Fields& file, Concept& subject, std::vector<ConceptQuery>& queries) {
    if (!file.has("concept")) return;
    const Fields f = file.object("concept");
    subject.name = f.text("name", "");
    subject.description = f.text("description", "");
    subject.source = f.text("source", "");
    f.each("words", false, [&](const Json& w, const std::string& at) { subject.words.push_back(f.as_text(w, at)); });
    f.each("queries", false, [&](const Json& j, const std::string& at) {
        const Fields q(j, f.file(), at);
        ConceptQuery query;
        query.word = q.text("word");
        q.each("pieces", false, [&](const Json& p, const std::string& pat) { query.pieces.push_back(q.as_text(p, pat)); });
        q.each("ids", false, [&](const Json& id, const std::string& iat) { query.ids.push_back(q.as_integer(id, iat)); });
        query.split = q.flag("split", false);
        queries.push_back(std::move(query));
    });
}

MatchSettings match_settings_read(const Fields& f) {
    MatchSettings s;
    s.k = f.integer("k", 1, 1 << 20, s.k);
    s.search = f.text("search", s.search);
    s.token_cosine = f.number("token_cosine", -kCosineBound, kCosineBound, s.token_cosine);
    s.keep_purity = f.number("keep_purity", 0, 1, s.keep_purity);
    s.keep_cosine = f.number("keep_cosine", -kCosineBound, kCosineBound, s.keep_cosine);
    return s;
}

// The "layer" and "index" of a neuron entry or a decision: non-negative, and within int32 (the
// engine's neuron ids).
std::pair<int64_t, int64_t> position_read(const Fields& f) {
    const int64_t layer = f.count("layer"), index = f.count("index");
    if (layer > std::numeric_limits<int32_t>::max() || index > std::numeric_limits<int32_t>::max())
        f.wrong(f.name(layer > index ? "layer" : "index"), "out of range");
    return {layer, index};
}

// A neuron entry; `position` (0-based) gives the default rank, `d_ff` (when known) the flat index,
// which a stored `flat` must agree with.
Neuron neuron_read(const Json& j, const std::string& file, const std::string& at, size_t position, int64_t d_ff) {
    const Fields f(j, file, at);
    Neuron n;
    n.rank = f.integer("rank", static_cast<int64_t>(position) + 1);
    std::tie(n.layer, n.index) = position_read(f);
    const int64_t flat = d_ff > 0 ? n.layer * d_ff + n.index : -1;
    n.flat = f.integer("flat", flat);
    if (d_ff > 0 && n.flat != flat)
        f.wrong(f.name("flat"), cat(n.flat, " is not neuron ", neuron_name(n.layer, n.index), " (layer * d_ff + index = ", flat, ")"));
    n.matched_token = f.text("matched_token", "");
    n.cosine = f.real("cosine", -kCosineBound, kCosineBound);
    if (f.has("cosines")) {
        const Fields c = f.object("cosines");
        for (const auto& [key, value] : c.json().items())
            n.cosines.emplace_back(key, c.as_float(value, c.name(key), -kCosineBound, kCosineBound));
    }
    n.purity = f.real("purity", 0, 1, 0.0f);
    const std::string suggested = f.text("suggested", "reject");
    if (suggested != "keep" && suggested != "reject") f.wrong(f.name("suggested"), "expected \"keep\" or \"reject\"");
    n.suggest_keep = suggested == "keep";
    f.each("top_tokens", false, [&](const Json& tj, const std::string& tat) {
        const Fields t(tj, file, tat);
        TopToken tok;
        const int64_t id = t.count("id");
        if (id > std::numeric_limits<int32_t>::max()) t.wrong(t.name("id"), "out of range");
        tok.id = static_cast<int32_t>(id);
        tok.piece = t.text("piece", "");
        tok.prob = t.real("p", 0, 1, 0.0f);
        tok.on_concept = t.flag("on_concept", false);
        n.top_tokens.push_back(std::move(tok));
    });
    n.decision = verdict_from(f, "decision");
    n.reason = f.text("reason", "");
    n.decided_by = f.text("decided_by", "");
    n.in_set = f.flag("in_set", false);
    return n;
}

Decision decision_read(const Fields& f) {
    Decision d;
    std::tie(d.layer, d.index) = position_read(f);
    const std::string verdict = f.text("decision");
    if (verdict != "keep" && verdict != "reject") f.wrong(f.name("decision"), cat("'", verdict, "' must be \"keep\" or \"reject\""));
    d.keep = verdict == "keep";
    d.reason = f.text("reason", "");
    d.time = f.text("time", "");
    return d;
}

std::vector<Neuron> neurons_read(const Fields& f, const char* key, bool required, int64_t d_ff) {
    std::vector<Neuron> out;
    f.each(key, required, [&](const Json& j, const std::string& at) { out.push_back(neuron_read(j, f.file(), at, out.size(), d_ff)); });
    return out;
}

// ---- writing ----

Json model_json(const ModelInfo& m) {
    Json j = {{"fingerprint", m.fingerprint}};
    if (!m.source_fingerprint.empty()) j["source_fingerprint"] = m.source_fingerprint;
    j.update(Json{{"dir", m.dir}, {"layers", m.layers}, {"d_model", m.d_model}, {"d_ff", m.d_ff}, {"vocab_rows", m.vocab_rows}});
    return j;
}

Json concept_json(const Concept& c, const std::vector<ConceptQuery>& queries) {
    Json q = Json::array();
    for (const auto& x : queries) q.push_back({{"word", x.word}, {"pieces", x.pieces}, {"ids", x.ids}, {"split", x.split}});
    return {{"name", c.name}, {"description", c.description}, {"words", c.words}, {"source", c.source}, {"queries", q}};
}

Json match_settings_json(const MatchSettings& s) {
    return {{"k", s.k}, {"search", s.search}, {"token_cosine", s.token_cosine}, {"keep_purity", s.keep_purity},
            {"keep_cosine", s.keep_cosine}};
}

// `with_decision`: the neuron-set fields; `with_in_set`: also whether it is in the set.
Json neuron_json(const Neuron& n, bool with_decision, bool with_in_set) {
    Json cosines = Json::object();
    for (const auto& [key, value] : n.cosines) cosines[key] = value;
    Json top = Json::array();
    for (const auto& t : n.top_tokens) top.push_back({{"id", t.id}, {"piece", t.piece}, {"p", t.prob}, {"on_concept", t.on_concept}});
    Json j = {{"rank", n.rank},
              {"layer", n.layer},
              {"index", n.index},
              {"flat", n.flat},
              {"matched_token", n.matched_token},
              {"cosine", n.cosine},
              {"cosines", cosines},
              {"purity", n.purity},
              {"suggested", n.suggest_keep ? "keep" : "reject"},
              {"top_tokens", top}};
    if (with_decision) {
        j["decision"] = verdict_name(n.decision);
        j["reason"] = n.reason;
        j["decided_by"] = n.decided_by;
    }
    if (with_in_set) j["in_set"] = n.in_set;
    return j;
}

Json neurons_json(const std::vector<Neuron>& neurons, bool with_decision, bool with_in_set) {
    Json out = Json::array();
    for (const auto& n : neurons) out.push_back(neuron_json(n, with_decision, with_in_set));
    return out;
}

}  // namespace

const char* verdict_name(Verdict v) { return v == Verdict::keep ? "keep" : v == Verdict::reject ? "reject" : "undecided"; }

std::string neuron_name(int64_t layer, int64_t index) { return cat(layer, ":", index); }

Candidates candidates_from_json(const Json& j, const std::string& path) {
    check_schema(j, path, "interp.candidates/1");
    const Fields f(j, path, "");
    Candidates c;
    c.model = model_read(f);
    if (f.has("cache")) {
        const Fields k = f.object("cache");
        c.cache.path = k.text("path", "");
        c.cache.layer_begin = k.integer("layer_begin", 0);
        c.cache.layer_end = k.integer("layer_end", 0);
        c.cache.k = k.integer("k", 0);
    }
    concept_read(f, c.subject, c.queries);
    if (f.has("parameters")) c.parameters = match_settings_read(f.object("parameters"));
    c.neurons = neurons_read(f, "neurons", true, c.model.d_ff);
    // A candidate carries no decision (a set does): fields a hand-edited file adds are not kept,
    // so that what is read is what candidates_to_json writes back.
    for (Neuron& n : c.neurons) n.decision = Verdict::undecided, n.reason.clear(), n.decided_by.clear(), n.in_set = false;
    return c;
}

Candidates candidates_read(const std::string& path) { return candidates_from_json(json_read_file_ordered(path), path); }

NeuronSet neuron_set_from_json(const Json& j, const std::string& path) {
    check_schema(j, path, "interp.neuron_set/1");
    const Fields f(j, path, "");
    NeuronSet s;
    s.model = model_read(f);
    concept_read(f, s.subject, s.queries);
    if (f.has("source")) {
        const Fields src = f.object("source");
        s.candidates_path = src.text("candidates", "");
        s.decisions_path = src.text("decisions", "");
    }
    if (f.has("parameters")) {
        const Fields p = f.object("parameters");
        s.keep = p.integer("keep", s.keep);
        s.automatic = p.flag("automatic", false);
        if (p.has("match")) s.match = match_settings_read(p.object("match"));
    }
    s.neurons = neurons_read(f, "neurons", true, s.model.d_ff);
    for (Neuron& n : s.neurons) n.in_set = true;
    s.considered = neurons_read(f, "considered", false, s.model.d_ff);
    if (const Json* manual = f.find("manual_decisions")) s.manual_decisions = decisions_from_json(*manual, path, "manual_decisions");
    return s;
}

NeuronSet neuron_set_read(const std::string& path) { return neuron_set_from_json(json_read_file_ordered(path), path); }

std::vector<Decision> decisions_from_json(const Json& list, const std::string& path, const std::string& at) {
    if (!list.is_array()) fail(path, ": ", at, ": expected a list");
    std::vector<Decision> out;
    std::map<std::pair<int64_t, int64_t>, std::string> seen;  // neuron -> the entry that decided it
    for (size_t i = 0; i < list.size(); ++i) {
        const std::string entry = cat(at, "[", i, "]");
        Decision d = decision_read(Fields(list[i], path, entry));
        auto [it, fresh] = seen.emplace(std::make_pair(d.layer, d.index), entry);
        if (!fresh) fail(path, ": ", entry, ": neuron ", neuron_name(d.layer, d.index), " already decided in ", it->second);
        out.push_back(std::move(d));
    }
    return out;
}

std::vector<Decision> decisions_read(const std::string& path) {
    const Json j = json_read_file_ordered(path);
    if (!j.is_array())
        fail(path, ": not a JSON list of decisions ([{\"layer\": 17, \"index\": 3, \"decision\": \"reject\", \"reason\": \"...\"}])");
    return decisions_from_json(j, path, "decisions");
}

Json candidates_to_json(const Candidates& c) {
    std::map<int64_t, int64_t> histogram;
    for (const auto& n : c.neurons) ++histogram[n.layer];
    Json layers = Json::object();
    for (const auto& [layer, count] : histogram) layers[std::to_string(layer)] = count;
    return {{"schema", "interp.candidates/1"},
            {"provenance", provenance_json(this_run())},
            {"model", model_json(c.model)},
            {"cache", {{"path", c.cache.path}, {"layer_begin", c.cache.layer_begin}, {"layer_end", c.cache.layer_end}, {"k", c.cache.k}}},
            {"concept", concept_json(c.subject, c.queries)},
            {"parameters", match_settings_json(c.parameters)},
            {"layer_histogram", layers},
            {"neurons", neurons_json(c.neurons, false, false)}};
}

void candidates_write(const std::string& path, const Candidates& c) { json_write_file(path, candidates_to_json(c)); }

Json neuron_set_to_json(const NeuronSet& s) {
    int64_t undecided = 0;
    for (const auto& n : s.considered) undecided += n.decision == Verdict::undecided;
    return {{"schema", "interp.neuron_set/1"},
            {"provenance", provenance_json(this_run())},
            {"model", model_json(s.model)},
            {"concept", concept_json(s.subject, s.queries)},
            {"source", {{"candidates", s.candidates_path}, {"decisions", s.decisions_path}}},
            {"parameters", {{"keep", s.keep}, {"automatic", s.automatic}, {"match", match_settings_json(s.match)}}},
            {"summary", {{"candidates", s.considered.size()}, {"in_set", s.neurons.size()}, {"undecided", undecided}}},
            {"neurons", neurons_json(s.neurons, true, false)},
            {"considered", neurons_json(s.considered, true, true)},
            {"manual_decisions", decisions_to_json(s.manual_decisions)}};
}

void neuron_set_write(const std::string& path, const NeuronSet& s) { json_write_file(path, neuron_set_to_json(s)); }

Json decisions_to_json(const std::vector<Decision>& decisions) {
    Json out = Json::array();
    for (const auto& d : decisions) {
        Json j = {{"layer", d.layer}, {"index", d.index}, {"decision", d.keep ? "keep" : "reject"}, {"reason", d.reason}};
        if (!d.time.empty()) j["time"] = d.time;
        out.push_back(std::move(j));
    }
    return out;
}

void neurons_check_fit(const ModelInfo& made_for, const std::vector<Neuron>& neurons, const std::string& path,
                       const ModelInfo& actual) {
    // A GGUF that interp convert wrote is the checkpoint it came from, in llama.cpp's format: a
    // neuron is the same (layer, index) in both, so files made on either apply to the other.
    const bool same = made_for.fingerprint == actual.fingerprint ||
                      (!actual.source_fingerprint.empty() && made_for.fingerprint == actual.source_fingerprint) ||
                      (!made_for.source_fingerprint.empty() && made_for.source_fingerprint == actual.fingerprint);
    if (!same)
        fail(path, ": made for another model (fingerprint ", made_for.fingerprint, "; ", actual.dir, " is ", actual.fingerprint,
             "): interp match and filter make neurons of this one");
    for (const auto& n : neurons)
        if (n.layer >= actual.layers || n.index >= actual.d_ff)
            fail(path, ": neuron ", neuron_name(n.layer, n.index), " does not exist in ", actual.dir, " (", actual.layers,
                 " layers of ", actual.d_ff, " neurons)");
}

}  // namespace interp
