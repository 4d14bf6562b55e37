// Text for training the tokenizer of synthetic checkpoints: robot-manipulation instructions in
// English (the words concepts are made of: up, down, lift, fast, open...) mixed with generated
// pseudo-words, enough distinct ones that a BPE vocabulary of the requested size can be learnt.
// Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace interp::model {

// Words every synthetic tokenizer holds as single pieces ("▁up"), so concepts and plants find them.
const std::vector<std::string>& synth_concept_words();

// Training sentences for a tokenizer of `vocab_size` pieces (two per piece).
std::vector<std::string> synth_corpus(int64_t vocab_size, uint64_t seed);

}  // namespace interp::model
