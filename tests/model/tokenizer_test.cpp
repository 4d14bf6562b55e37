#include "src/model/tokenizer.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "src/core/error.h"

using namespace interp;
using namespace interp::model;

TEST_CASE("tokenizer: the synthetic tokenizer holds concept words as single pieces") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    Tokenizer t = Tokenizer::load((dir / "m" / "tokenizer.model").string());
    CHECK(t.available());
    CHECK(t.size() == 512);
    CHECK(t.bos_id() == 1);
    CHECK(t.eos_id() == 2);
    auto up = t.find_word("up");
    REQUIRE(up);
    CHECK(t.piece(*up) == "\xe2\x96\x81up");
    CHECK(t.find_piece("\xe2\x96\x81up") == up);
    CHECK_FALSE(t.find_word("zzzzqqqq"));
    CHECK(t.piece(512) == "<pad:512>");  // past the pieces: a padding row
    const auto ids = t.encode("move up");
    CHECK(t.decode(ids) == "move up");
    CHECK(ids.back() == *up);
}

TEST_CASE("tokenizer: without a tokenizer ids print as <id>") {
    Tokenizer t;
    CHECK_FALSE(t.available());
    CHECK(t.size() == 0);
    CHECK(t.piece(17) == "<17>");
    CHECK(t.decode({3, 4}) == "<3><4>");
    CHECK_FALSE(t.find_word("up"));
}

TEST_CASE("tokenizer: a file that is not a SentencePiece model is an error naming it") {
    test::TempDir dir;
    test::write_file(dir / "tokenizer.model", "this is not a protobuf");
    try {
        Tokenizer::load((dir / "tokenizer.model").string());
        FAIL("expected an error");
    } catch (const Error& e) {
        CHECK(std::string(e.what()).find((dir / "tokenizer.model").string() + ": not a SentencePiece model") == 0);
    }
}
