// The token layout of one control step of the embedded VLA, shared by training and acting:
//
//   BOS, slots prefix vectors (the projected observation), the instruction's pieces, the
//   separator word, then the phrase: one word per grammar slot.
//
// The logits at the separator choose the first slot's word, the logits at each phrase word the
// next slot's; the last slot's word is never fed. Training feeds each slot's most probable label
// word (teacher forcing); acting feeds the word it chose greedily.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/model/tokenizer.h"
#include "src/vla/grammar.h"

namespace interp::vla {

struct PhraseTokens {
    int64_t separator = -1;
    std::vector<std::vector<int64_t>> slot_words;  // per slot, the piece id of each word
};

// The grammar's words as pieces of `tokenizer`. Throws Error "`where`: ..." naming the first word
// that is not one piece (a vocabulary trained without the grammar).
PhraseTokens phrase_tokens(const model::Tokenizer& tokenizer, const Grammar& grammar, const std::string& where);

// The instruction's pieces (SentencePiece's encoding of the text, no BOS).
std::vector<int64_t> instruction_tokens(const model::Tokenizer& tokenizer, const std::string& instruction);

// Positions of one step: 1 + slots + instruction + 1 (separator) + slots of the phrase - 1.
inline int64_t step_length(int64_t prefix_slots, int64_t instruction, int64_t phrase_slots) {
    return 1 + prefix_slots + instruction + 1 + phrase_slots - 1;
}

}  // namespace interp::vla
