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

class Tokenizer {
public:
    Tokenizer();  // no tokenizer: every id prints as "<id>"
    ~Tokenizer();
    Tokenizer(Tokenizer&&) noexcept;
    Tokenizer& operator=(Tokenizer&&) noexcept;

    // Loads a tokenizer.model file; throws Error naming it when it is not a SentencePiece model.
    static Tokenizer load(const std::string& path);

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

}  // namespace interp::model
