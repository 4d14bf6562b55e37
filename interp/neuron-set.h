// The neuron files (docs/DESIGN.md, "File formats") as typed structs, with one reader and one writer each.
//
//   interp.candidates/1  the output of matching: model fingerprint and shape, the cache matched,
//                        the concept and its queries, parameters, and `neurons` (rank, layer,
//                        index, flat, matched_token, cosine, cosines, purity, suggested, top_tokens).
//   interp.neuron_set/1  the set to steer: `neurons` (the strongest accepted candidates, same
//                        fields plus decision, reason, decided_by) and `considered` (every
//                        candidate with its decision and whether it is in the set), plus the manual
//                        decisions verbatim. Nothing a person decided is dropped on the way.
//
// Everything that reads these files (filter, report, the workbench, forward, the steering runner)
// reads them here: a malformed field is one Error naming the file and the field
// ("set.json: neurons[3].layer: expected an integer"), the same whichever command met it.
// Reading what was written gives back the same structs.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "interp/concepts.h"

namespace interp {

// The model a file was made for (its "model" object); only the fingerprint is required.
struct ModelInfo {
    std::string fingerprint;
    std::string dir;
    int64_t layers = 0, d_model = 0, d_ff = 0, vocab_rows = 0;
    std::string source_fingerprint;  // a GGUF interp convert wrote: the checkpoint it came from ("" otherwise)
    bool operator==(const ModelInfo&) const = default;
};

struct TopToken {
    int32_t id = 0;
    std::string piece;
    float prob = 0;
    bool on_concept = false;
    bool operator==(const TopToken&) const = default;
};

enum class Verdict : int8_t { undecided, keep, reject };
const char* verdict_name(Verdict v);  // "undecided", "keep", "reject"

// One neuron, as matching finds it and as a neuron set keeps it.
struct Neuron {
    int64_t rank = 0;  // 1-based, by descending cosine
    int64_t layer = 0, index = 0, flat = 0;
    std::string matched_token;  // the concept word it is nearest to
    float cosine = 0;           // to that word's query
    std::vector<std::pair<std::string, float>> cosines;  // to every query, in query order
    float purity = 0;           // share of the top-token mass on the concept
    bool suggest_keep = false;  // purity and cosine at or above the match's thresholds
    std::vector<TopToken> top_tokens;
    // In a neuron set: the verdict, why, who gave it ("person", "auto", "nobody"), and whether the
    // neuron made it into the set (of `considered`; every one of `neurons` is in it).
    Verdict decision = Verdict::undecided;
    std::string reason, decided_by;
    bool in_set = false;
    bool operator==(const Neuron&) const = default;
};

// "9:117", the name errors and tables use.
std::string neuron_name(int64_t layer, int64_t index);

// The parameters of the match that found the candidates (its "parameters" object).
struct MatchSettings {
    int64_t k = 5;
    std::string search = "exact";  // "exact" or "index"
    double token_cosine = 0.4, keep_purity = 0.75, keep_cosine = 0.5;
    bool operator==(const MatchSettings&) const = default;
};

struct CacheInfo {
    std::string path;
    int64_t layer_begin = 0, layer_end = 0, k = 0;
    bool operator==(const CacheInfo&) const = default;
};

struct Candidates {
    ModelInfo model;
    CacheInfo cache;
    Concept subject;
    std::vector<ConceptQuery> queries;  // as the tokenizer split the words (no embeddings stored)
    MatchSettings parameters;
    std::vector<Neuron> neurons;  // ranked, best cosine first
    bool operator==(const Candidates&) const = default;
};

// A person's verdict on one neuron, as decisions files, a set's manual_decisions and workbench
// sessions hold it: {"layer", "index", "decision": "keep"|"reject", "reason", "time"} (reason and
// time optional; time is ISO 8601 UTC, "" when not recorded).
struct Decision {
    int64_t layer = 0, index = 0;
    bool keep = false;
    std::string reason;
    std::string time;
    bool operator==(const Decision&) const = default;
};

struct NeuronSet {
    ModelInfo model;
    Concept subject;
    std::vector<ConceptQuery> queries;
    std::string candidates_path, decisions_path;  // where it came from
    int64_t keep = 10;                            // neurons in the set at most
    bool automatic = false;                       // undecided candidates decided by the suggestion
    MatchSettings match;
    std::vector<Neuron> neurons;                  // the set to steer
    std::vector<Neuron> considered;               // every candidate, with its decision
    std::vector<Decision> manual_decisions;       // as the decisions file gave them
    bool operator==(const NeuronSet&) const = default;
};

// Readers: throw Error "PATH: FIELD: what is wrong" (also for a file of another schema). The JSON
// keeps its key order, since `cosines` follows the queries' order.
Candidates candidates_from_json(const nlohmann::ordered_json& j, const std::string& path);
Candidates candidates_read(const std::string& path);
NeuronSet neuron_set_from_json(const nlohmann::ordered_json& j, const std::string& path);
NeuronSet neuron_set_read(const std::string& path);
// A list of decisions named `at` inside `path` ("manual_decisions", a session's "decisions"):
// errors name the field ("d.json: decisions[1].layer: expected an integer"), and a neuron decided
// twice is one.
std::vector<Decision> decisions_from_json(const nlohmann::ordered_json& list, const std::string& path, const std::string& at);
// A decisions file, the plain list a person writes (README, `interp filter --decisions`); its
// entries are named decisions[i].
std::vector<Decision> decisions_read(const std::string& path);

// Writers: the JSON, and the file (atomically).
nlohmann::ordered_json candidates_to_json(const Candidates& c);
void candidates_write(const std::string& path, const Candidates& c);
nlohmann::ordered_json neuron_set_to_json(const NeuronSet& s);
void neuron_set_write(const std::string& path, const NeuronSet& s);
nlohmann::ordered_json decisions_to_json(const std::vector<Decision>& decisions);

// Throws Error naming `path` unless the file was made for `actual` (same fingerprint) and every
// one of `neurons` exists in it.
void neurons_check_fit(const ModelInfo& made_for, const std::vector<Neuron>& neurons, const std::string& path,
                       const ModelInfo& actual);

}  // namespace interp
