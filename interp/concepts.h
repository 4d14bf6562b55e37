// Concepts (concepts/*.json, schema in concepts/README.md) and the queries they become on a
// model: each word's token embedding, or the mean of its pieces' embeddings when the tokenizer
// splits it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/checkpoint.h"

namespace interp {

struct Concept {
    std::string name;
    std::string description;
    std::vector<std::string> words;
    bool case_variants = false;
    std::string source;  // the file it came from, or "--tokens"
};

// Reads a concept file; throws Error naming the file and the field at fault.
Concept concept_load(const std::string& path);
// concepts/NAME.json from the folder of shipped concepts (INTERP_CONCEPTS overrides it).
Concept concept_named(const std::string& name);
// An ad-hoc concept from "a,b,c".
Concept concept_from_words(const std::string& comma_separated);
// The folder shipped concepts are read from.
std::string concepts_dir();

struct ConceptQuery {
    std::string word;                 // as the concept names it
    std::vector<int64_t> ids;         // the pieces it maps to
    std::vector<std::string> pieces;  // their text ("▁up")
    bool split = false;               // several pieces: the query is their mean embedding
    std::vector<float> embedding;     // d_model values
};

// The queries of `subject` on `ck` (case variants, when enabled, are queries of the same word).
// Throws Error naming a word the vocabulary lacks, or when the model has no tokenizer.
std::vector<ConceptQuery> concept_queries(const Concept& subject, const Checkpoint& ck);

}  // namespace interp
