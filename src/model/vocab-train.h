// Trains a SentencePiece vocabulary (tokenizer.model) here, with libsentencepiece's trainer, for a
// model built in this workbench (the embedded policy: its instructions, action phrases and some
// English). LLaMA's conventions, as the tokenizer of every checkpoint interp reads: <unk>, <s>,
// </s> at ids 0, 1, 2, no padding piece, byte fallback (any character encodes, as <0xNN> pieces
// where it has none), identity normalisation, digits split. Words the caller names (the motion
// words "▁up", "▁down", ...) are user-defined symbols: each is one piece wherever it occurs.
//
// Deterministic: the same sentences and parameters give the same bytes (tested). The trainer runs
// on one thread: 0.1.97's unigram scores come out different with more (its EM sums are added in
// another order), BPE's pieces do not. There is no seed to give: the bytes do not depend on
// libsentencepiece's random generator, which 0.1.97 uses to sample a corpus down to
// input_sentence_size (never set here). Checked: two trainings in one process (the generator
// moved on between them) and trainings after SetRandomGeneratorSeed(0) and (12345) give the same bytes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace interp::model {

enum class VocabModel { bpe, unigram };

struct VocabParams {
    int64_t vocab_size = 1000;               // pieces, the control and byte pieces included
    VocabModel model = VocabModel::bpe;      // LLaMA's; unigram is SentencePiece's default
    std::vector<std::string> user_symbols;   // whole pieces; "▁up" (U+2581 first) for the word after a space
};

// Trains on `sentences` and returns the serialised model (the bytes of a tokenizer.model). Throws
// Error, in one line, for no sentences, a user symbol that is empty, repeated or holds a comma
// or whitespace, a vocabulary too small for what it must hold (control, byte and user pieces,
// and every character of the sentences), or anything else the trainer refuses.
std::string vocab_train(const std::vector<std::string>& sentences, const VocabParams& params);

// vocab_train, written to `path` atomically (nothing is written when training fails).
void vocab_train_file(const std::string& path, const std::vector<std::string>& sentences, const VocabParams& params);

}  // namespace interp::model
