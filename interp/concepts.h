// Concepts (concepts/*.json, schema in concepts/README.md) and the queries they become on a
// model: each word's token embedding, or the mean of its pieces' embeddings when the tokenizer
// splits it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embeddings/mixture-search.h"
#include "src/model/checkpoint.h"

namespace interp {

struct Concept {
    std::string name;
    std::string description;
    std::vector<std::string> words;
    bool case_variants = false;
    std::string source;  // the file it came from, or "--tokens"
    bool operator==(const Concept&) const = default;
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
    std::vector<float> embedding;     // d_model values (empty when read back from a candidates file)
    bool operator==(const ConceptQuery&) const = default;
};

// The queries of `subject` on `ck` (case variants, when enabled, are queries of the same word).
// Throws Error naming a word the vocabulary lacks, or when the model has no tokenizer.
std::vector<ConceptQuery> concept_queries(const Concept& subject, const model::Checkpoint& ck);

// The checkpoint's embed_tokens as the embeddings module sees it.
embeddings::TokenEmbeddings token_embeddings(const model::Checkpoint& ck);

// A query as every search asks it: its pieces, weighted equally (the mean of their embeddings).
embeddings::TokenMixture query_mixture(const ConceptQuery& q);

}  // namespace interp
