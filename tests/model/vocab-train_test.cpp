#include "src/model/vocab-train.h"

#include <algorithm>
#include <doctest/doctest.h>

#include "helpers.h"
#include "src/model/synth-corpus.h"
#include "src/model/tokenizer.h"

using namespace interp;
using namespace interp::model;

namespace {

const std::vector<std::string> kMotionWords = {"up",   "down", "left",  "right", "forward", "backward",
                                               "fast", "slow", "open",  "close", "hold"};

std::vector<std::string> motion_symbols() {
    std::vector<std::string> symbols;
    for (const auto& w : kMotionWords) symbols.push_back("\xe2\x96\x81" + w);
    return symbols;
}

// A policy's corpus: instructions, every action phrase of the grammar (z, x, y, speed, gripper),
// and generated robot-instruction English.
std::vector<std::string> policy_corpus() {
    std::vector<std::string> s = {"pick up the red cube and put it in the box", "push the blue block to the left",
                                  "open the drawer slowly", "lift the green ball above the table",
                                  "move the gripper down and close it on the handle"};
    for (const char* z : {"up", "down", "hold"})
        for (const char* x : {"forward", "backward", "hold"})
            for (const char* y : {"left", "right", "hold"})
                for (const char* speed : {"fast", "slow"})
                    for (const char* grip : {"open", "close"})
                        s.push_back(std::string(z) + " " + x + " " + y + " " + speed + " " + grip);
    const auto english = synth_corpus(600, 7);
    s.insert(s.end(), english.begin(), english.begin() + std::min<size_t>(english.size(), 300));
    return s;
}

}  // namespace

TEST_CASE("vocab-train: the motion words are whole pieces, the sentences round-trip, and two trainings give the same bytes") {
    const auto corpus = policy_corpus();
    for (VocabModel model : {VocabModel::bpe, VocabModel::unigram}) {
        CAPTURE(model == VocabModel::bpe ? "bpe" : "unigram");
        test::TempDir dir;
        VocabParams p;
        p.vocab_size = 600;
        p.model = model;
        p.user_symbols = motion_symbols();
        const auto path = dir / "tokenizer.model";
        vocab_train_file(path.string(), corpus, p);
        const std::string bytes = test::read_file(path);
        CHECK(vocab_train(corpus, p) == bytes);

        const Tokenizer tk = Tokenizer::load(path.string());
        CHECK(tk.size() == 600);
        CHECK(tk.bos_id() == 1);
        CHECK(tk.eos_id() == 2);
        for (const auto& word : kMotionWords) {
            CAPTURE(word);
            const auto id = tk.find_word(word);
            REQUIRE(id.has_value());
            // One piece inside a phrase too, whatever stands next to it.
            const auto ids = tk.encode("move " + word + " now");
            CHECK(std::count(ids.begin(), ids.end(), *id) == 1);
        }
        for (const auto& sentence : corpus) {
            CAPTURE(sentence);
            CHECK(tk.decode(tk.encode(sentence)) == sentence);
        }
        // Byte fallback: a character the sentences never had still encodes and decodes.
        CHECK(tk.decode(tk.encode("up \xc3\xa9 fast")) == "up \xc3\xa9 fast");
    }
}

TEST_CASE("vocab-train: bad input is refused in one line and nothing is written") {
    test::TempDir dir;
    const auto path = dir / "tokenizer.model";
    VocabParams p;
    p.vocab_size = 600;
    p.user_symbols = motion_symbols();
    auto error = [&](const std::vector<std::string>& sentences, const VocabParams& params) {
        const std::string e = test::error_of([&] { vocab_train_file(path.string(), sentences, params); });
        CHECK(!test::fs::exists(path));
        CHECK(e.find('\n') == std::string::npos);
        return e;
    };
    CHECK(error({}, p) == "vocab-train: no sentences to train on");
    CHECK(error({"", ""}, p) == "vocab-train: no sentences to train on");

    VocabParams small = p;
    small.vocab_size = 270;  // 3 control + 256 byte + 11 motion pieces leave none for the characters
    CHECK(error({"up and down"}, small) ==
          "vocab-train: a vocabulary of 270 pieces is too small: its 3 control, 256 byte and 11 user-defined pieces and "
          "the 4 characters of the sentences need at least 274 (and more for words)");
    small.vocab_size = 274;  // exactly enough: it trains
    CHECK(test::error_of([&] { vocab_train({"up and down"}, small); }) == "");
    small.model = VocabModel::unigram;
    CHECK(test::error_of([&] { vocab_train({"up and down"}, small); }) == "");
    CHECK(error({"up down", "left right"}, p) ==
          "vocab-train: the sentences hold nothing but user symbols: there is no other text to learn from");

    VocabParams bad = p;
    bad.user_symbols.push_back("\xe2\x96\x81up");
    CHECK(error({"up"}, bad) == "vocab-train: user symbol \"\xe2\x96\x81up\" is given twice");
    bad.user_symbols = {"a,b"};
    CHECK(error({"up"}, bad).find("user symbol \"a,b\" holds a comma or whitespace") != std::string::npos);
    bad.user_symbols = {""};
    CHECK(error({"up"}, bad) == "vocab-train: user symbol \"\" is empty");

    // What the trainer itself refuses comes through in one line: a unigram vocabulary larger than
    // a tiny corpus can fill.
    VocabParams big = p;
    big.model = VocabModel::unigram;
    big.vocab_size = 5000;
    CHECK(error({"pick the cube"}, big).rfind("vocab-train: libsentencepiece's trainer refuses: ", 0) == 0);
}
