#include "interp/concepts.h"

#include <cctype>
#include <cstdlib>
#include <filesystem>

#include "src/core/error.h"
#include "src/core/json-file.h"

namespace interp {

namespace {

bool is_byte_piece(const std::string& piece) { return piece.size() == 6 && piece.rfind("<0x", 0) == 0; }

}  // namespace

embeddings::TokenEmbeddings token_embeddings(const model::Checkpoint& ck) {
    const model::WeightView& e = ck.embed_tokens();
    return embeddings::TokenEmbeddings{e.data, e.dtype, e.rows(), e.cols()};
}

std::string concepts_dir() {
    if (const char* env = std::getenv("INTERP_CONCEPTS"); env && *env) return env;
    return INTERP_CONCEPTS_DIR;
}

Concept concept_load(const std::string& path) {
    const nlohmann::json j = json_read_file(path);
    if (!j.is_object()) fail(path, ": not a JSON object");
    if (json_get_string(j, "schema", path) != "interp.concept/1")
        fail(path, ": schema '", j["schema"].get<std::string>(), "', expected 'interp.concept/1'");
    Concept c;
    c.name = json_get_string(j, "name", path);
    if (j.contains("description")) c.description = json_get_string(j, "description", path);
    if (j.contains("case_variants")) c.case_variants = json_get_bool(j, "case_variants", path);
    if (!j.contains("words") || !j["words"].is_array() || j["words"].empty())
        fail(path, ": 'words' must be a non-empty list of strings");
    for (const auto& w : j["words"]) {
        if (!w.is_string() || w.get<std::string>().empty()) fail(path, ": 'words' must be a non-empty list of strings");
        c.words.push_back(w.get<std::string>());
    }
    c.source = path;
    return c;
}

Concept concept_named(const std::string& name) {
    const std::filesystem::path path = std::filesystem::path(concepts_dir()) / (name + ".json");
    if (!std::filesystem::exists(path)) {
        std::string known;
        if (std::filesystem::is_directory(concepts_dir()))
            for (const auto& e : std::filesystem::directory_iterator(concepts_dir()))
                if (e.path().extension() == ".json") known += (known.empty() ? "" : ", ") + e.path().stem().string();
        fail("unknown concept '", name, "' (known: ", known.empty() ? "none" : known, "; or use --concept-file or --tokens)");
    }
    return concept_load(path.string());
}

Concept concept_from_words(const std::string& list) {
    Concept c;
    c.name = "tokens";
    c.source = "--tokens";
    size_t start = 0;
    while (start <= list.size()) {
        size_t comma = list.find(',', start);
        std::string w = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        if (!w.empty()) c.words.push_back(w);
        start = comma == std::string::npos ? list.size() + 1 : comma + 1;
    }
    if (c.words.empty()) fail("--tokens: give at least one word (for example --tokens up,down)");
    return c;
}

std::vector<ConceptQuery> concept_queries(const Concept& c, const model::Checkpoint& ck) {
    const model::Tokenizer& tok = ck.tokenizer();
    if (!tok.available()) fail(ck.dir(), ": no tokenizer.model, so words cannot be mapped to tokens");
    std::vector<ConceptQuery> queries;
    for (const auto& word : c.words) {
        std::vector<std::string> spellings = {word};
        if (c.case_variants) {
            std::string title = word, upper = word;
            title[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(title[0])));
            for (auto& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
            for (const auto& s : {title, upper})
                if (s != word && tok.find_word(s)) spellings.push_back(s);
        }
        for (const auto& spelling : spellings) {
            ConceptQuery q;
            q.word = word;
            auto id = tok.find_word(spelling);
            if (!id) id = tok.find_piece(spelling);
            if (id) {
                q.ids = {*id};
            } else {
                q.ids = tok.encode(spelling);
                q.split = true;
                bool known = false;
                for (int64_t i : q.ids) {
                    const std::string piece = tok.piece(i);
                    known = known || (!is_byte_piece(piece) && piece != "<unk>" && piece != "\xe2\x96\x81");
                }
                if (!known || q.ids.empty())
                    fail("concept '", c.name, "': word '", spelling, "' is not in the vocabulary of ", ck.dir(),
                         " (it encodes only to byte pieces or <unk>)");
            }
            for (int64_t i : q.ids) q.pieces.push_back(tok.piece(i));
            q.embedding = embeddings::token_mixture_vector(token_embeddings(ck), query_mixture(q));
            queries.push_back(std::move(q));
        }
    }
    return queries;
}

embeddings::TokenMixture query_mixture(const ConceptQuery& q) {
    embeddings::TokenMixture mix;
    for (int64_t id : q.ids) mix.ids.push_back(static_cast<int32_t>(id));
    mix.weights.assign(mix.ids.size(), mix.ids.empty() ? 0.0f : 1.0f / static_cast<float>(mix.ids.size()));
    return mix;
}

}  // namespace interp
