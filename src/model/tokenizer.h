// The SentencePiece tokenizer beside the weights (tokenizer.model), used to turn token ids into
// readable pieces and words into ids. A checkpoint without one still works: ids print as "<id>".
// Ids past the tokenizer's pieces (OpenVLA pads 32000 pieces to 32064 rows) print as "<pad:id>".
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace interp::model {

// A vocabulary entry as SentencePiece and GGUF (tokenizer.ggml.*) both keep it. The types are
// SentencePiece's, which GGUF's token_type uses too.
struct TokenizerPiece {
    enum Type : int32_t { normal = 1, unknown = 2, control = 3, user_defined = 4, unused = 5, byte = 6 };
    std::string piece;
    float score = 0;
    int32_t type = normal;
};

// How a vocabulary given as pieces tokenizes (what GGUF's tokenizer.ggml.* keys say).
struct TokenizerSpec {
    int64_t bos_id = 1, eos_id = 2, unk_id = 0, pad_id = -1;
    bool add_dummy_prefix = true;  // a space before the text (tokenizer.ggml.add_space_prefix)
    bool byte_fallback = true;     // unknown characters as <0xNN> byte pieces
};

class Tokenizer {
public:
    Tokenizer();  // no tokenizer: every id prints as "<id>"
    ~Tokenizer();
    Tokenizer(Tokenizer&&) noexcept;
    Tokenizer& operator=(Tokenizer&&) noexcept;

    // Loads a tokenizer.model file; throws Error naming it when it is not a SentencePiece model.
    static Tokenizer load(const std::string& path);
    // A LLaMA-style tokenizer (SentencePiece BPE, no normalisation but the dummy prefix) over
    // these pieces, as llama.cpp's SPM tokenizer reads a GGUF's vocabulary. Throws Error naming
    // `source` when SentencePiece refuses them (a duplicate piece, an id out of range).
    static Tokenizer from_pieces(const std::vector<TokenizerPiece>& pieces, const TokenizerSpec& spec, const std::string& source);
    // The model file's bytes (a serialized ModelProto), and a tokenizer from them: a GGUF written
    // by interp convert keeps them (interp.tokenizer.model) beside tokenizer.ggml.*, so reading it
    // back tokenizes exactly as the checkpoint did, normaliser and unigram models included.
    std::string serialized() const;
    static Tokenizer from_serialized(const std::string& bytes, const std::string& source);
    // Every piece with its score and type, and the special ids: what a GGUF's tokenizer.ggml.* keys hold.
    std::vector<TokenizerPiece> pieces() const;
    TokenizerSpec spec() const;

    bool available() const;
    int64_t size() const;                       // number of pieces; 0 when unavailable
    std::string piece(int64_t id) const;        // "▁up", "<0x0A>", "<17>", "<pad:32010>"
    std::string word(int64_t id) const;         // the piece without its leading word marker: "up"
    std::optional<int64_t> find_piece(std::string_view piece) const;
    // The id of a whole word as it appears after a space ("up" -> "▁up"), if it is one piece.
    std::optional<int64_t> find_word(std::string_view word) const;
    std::vector<int64_t> encode(std::string_view text) const;
    std::string decode(const std::vector<int64_t>& ids) const;
    int64_t bos_id() const;
    int64_t eos_id() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// A piece for display with its control bytes escaped: newline and tab as \n and \t, other
// control bytes as \xNN; everything else (UTF-8 included) as it is.
std::string piece_escape_controls(std::string_view piece);

// A piece without its leading word marker "▁" ("▁up" -> "up"); any other text as it is.
std::string without_word_marker(std::string_view piece);

}  // namespace interp::model
