#include "src/vla/prompt.h"

#include "src/core/error.h"

namespace interp::vla {

PhraseTokens phrase_tokens(const model::Tokenizer& tokenizer, const Grammar& grammar, const std::string& where) {
    auto word = [&](const std::string& w) {
        const auto id = tokenizer.find_word(w);
        if (!id) fail(where, ": the tokenizer has no single piece for the grammar word '", w, "'");
        return *id;
    };
    PhraseTokens out;
    out.separator = word(grammar.separator);
    for (const Slot& s : grammar.slots) {
        std::vector<int64_t>& ids = out.slot_words.emplace_back();
        for (const std::string& w : s.words) ids.push_back(word(w));
    }
    return out;
}

std::vector<int64_t> instruction_tokens(const model::Tokenizer& tokenizer, const std::string& instruction) {
    return tokenizer.encode(instruction);
}

}  // namespace interp::vla
