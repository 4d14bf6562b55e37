// Activation evidence of a text model (interp evidence MODEL_DIR --text-file F): each listed
// neuron's activation at every token of every line, with its distribution and its top-activating
// contexts, the token marked in its line. The same file format as a policy's evidence
// (interp.evidence/1, "kind": "text"; steer/evidence-read.h reads both), without episodes.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/model/engine.h"
#include "src/model/neuron-id.h"

namespace interp {

struct TextEvidenceParams {
    std::vector<model::NeuronId> neurons;
    std::vector<std::string> words;  // per neuron, the concept word it was matched to ("" if unknown)
    std::string source, text_file;   // the set or candidates; the lines' file
    int top_contexts = 10;
    int bins = 20;
};

// One forward pass per line (a BOS before it), every activation recorded. Throws Error naming
// the file when it has no line to read.
nlohmann::ordered_json text_evidence_json(const model::Engine& engine, const std::vector<std::string>& lines, const TextEvidenceParams& params);

}  // namespace interp
