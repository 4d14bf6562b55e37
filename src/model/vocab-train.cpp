#include "src/model/vocab-train.h"

#include <algorithm>
#include <set>
#include <string_view>
#include <unordered_map>

#include <sentencepiece_trainer.h>

#include "src/core/atomic-file.h"
#include "src/core/error.h"

namespace interp::model {

namespace {

constexpr std::string_view kWordStart = "\xe2\x96\x81";  // U+2581, SentencePiece's word-start marker
constexpr int64_t kControlPieces = 3, kBytePieces = 256;  // <unk> <s> </s>; <0x00> ... <0xFF>

// The sentences as the trainer reads them, one at a time.
class SentenceList : public sentencepiece::SentenceIterator {
public:
    explicit SentenceList(const std::vector<std::string>& sentences) : sentences_(sentences) {}
    bool done() const override { return i_ >= sentences_.size(); }
    void Next() override { ++i_; }
    const std::string& value() const override { return sentences_[i_]; }
    sentencepiece::util::Status status() const override { return {}; }

private:
    const std::vector<std::string>& sentences_;
    size_t i_ = 0;
};

// The characters (UTF-8 code points) the trainer must make pieces of, with full character
// coverage: those of the sentences as it reads them (a word-start marker before the first word
// and for every space) outside the user symbols, which are cut out first, longest match first.
int64_t distinct_characters(const std::vector<std::string>& sentences, const std::vector<std::string>& symbols) {
    std::set<std::string> chars;
    for (const std::string& sentence : sentences) {
        if (sentence.empty()) continue;
        std::string text(kWordStart);
        for (char ch : sentence) ch == ' ' ? text += kWordStart : text += ch;
        for (size_t i = 0; i < text.size();) {
            size_t symbol = 0;
            for (const std::string& s : symbols)
                if (s.size() > symbol && text.compare(i, s.size(), s) == 0) symbol = s.size();
            if (symbol > 0) {
                i += symbol;
                continue;
            }
            const unsigned char lead = static_cast<unsigned char>(text[i]);
            const size_t n = lead < 0x80 ? 1 : lead >> 5 == 0x6 ? 2 : lead >> 4 == 0xe ? 3 : lead >> 3 == 0x1e ? 4 : 1;
            chars.insert(text.substr(i, n));
            i += n;
        }
    }
    return static_cast<int64_t>(chars.size());
}

void check_input(const std::vector<std::string>& sentences, const VocabParams& p) {
    if (std::none_of(sentences.begin(), sentences.end(), [](const std::string& s) { return !s.empty(); }))
        fail("vocab-train: no sentences to train on");
    std::set<std::string> seen;
    for (const std::string& symbol : p.user_symbols) {
        if (symbol.empty() || symbol == kWordStart) fail("vocab-train: user symbol \"", symbol, "\" is empty");
        if (symbol.find_first_of(", \t\n\r") != std::string::npos)
            fail("vocab-train: user symbol \"", symbol, "\" holds a comma or whitespace (write a space as ", kWordStart, ")");
        if (!seen.insert(symbol).second) fail("vocab-train: user symbol \"", symbol, "\" is given twice");
    }
    const int64_t chars = distinct_characters(sentences, p.user_symbols);
    const int64_t symbols = static_cast<int64_t>(p.user_symbols.size());
    // The trainer aborts the process on a corpus with nothing to learn from.
    if (chars == 0) fail("vocab-train: the sentences hold nothing but user symbols: there is no other text to learn from");
    const int64_t needed = kControlPieces + kBytePieces + symbols + chars;
    if (p.vocab_size < needed)
        fail("vocab-train: a vocabulary of ", p.vocab_size, " pieces is too small: its ", kControlPieces, " control, ",
             kBytePieces, " byte and ", symbols, " user-defined pieces and the ", chars,
             " characters of the sentences need at least ", needed, " (and more for words)");
}

}  // namespace

std::string vocab_train(const std::vector<std::string>& sentences, const VocabParams& p) {
    check_input(sentences, p);
    std::string symbols;
    for (const std::string& s : p.user_symbols) symbols += (symbols.empty() ? "" : ",") + s;
    size_t longest = 0;
    for (const std::string& s : sentences) longest = std::max(longest, s.size());
    const std::unordered_map<std::string, std::string> args = {
        {"model_type", p.model == VocabModel::bpe ? "bpe" : "unigram"},
        {"vocab_size", std::to_string(p.vocab_size)},
        {"character_coverage", "1.0"},
        {"byte_fallback", "true"},
        {"split_digits", "true"},
        {"normalization_rule_name", "identity"},
        {"remove_extra_whitespaces", "false"},
        {"unk_id", "0"},
        {"bos_id", "1"},
        {"eos_id", "2"},
        {"pad_id", "-1"},
        {"user_defined_symbols", symbols},
        {"max_sentence_length", std::to_string(std::max<size_t>(4192, longest))},  // none is dropped
        {"num_threads", "1"},
        {"minloglevel", "2"},
    };
    SentenceList list(sentences);
    std::string model;
    const auto status = sentencepiece::SentencePieceTrainer::Train(args, &list, &model);
    if (!status.ok()) fail("vocab-train: libsentencepiece's trainer refuses: ", status.message());
    return model;
}

void vocab_train_file(const std::string& path, const std::vector<std::string>& sentences, const VocabParams& params) {
    write_file_atomic(path, vocab_train(sentences, params));
}

}  // namespace interp::model
