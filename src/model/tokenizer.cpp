#include "src/model/tokenizer.h"

#include <cstdio>

#include <sentencepiece_processor.h>

#include "src/core/error.h"

namespace interp::model {

struct Tokenizer::Impl {
    sentencepiece::SentencePieceProcessor sp;
};

Tokenizer::Tokenizer() = default;
Tokenizer::~Tokenizer() = default;
Tokenizer::Tokenizer(Tokenizer&&) noexcept = default;
Tokenizer& Tokenizer::operator=(Tokenizer&&) noexcept = default;

Tokenizer Tokenizer::load(const std::string& path) {
    Tokenizer t;
    t.impl_ = std::make_unique<Impl>();
    auto status = t.impl_->sp.Load(path);
    if (!status.ok()) fail(path, ": not a SentencePiece model: ", status.message());
    return t;
}

bool Tokenizer::available() const { return impl_ != nullptr; }
int64_t Tokenizer::size() const { return impl_ ? impl_->sp.GetPieceSize() : 0; }

std::string Tokenizer::piece(int64_t id) const {
    if (!impl_) return cat("<", id, ">");
    if (id < 0 || id >= size()) return cat("<pad:", id, ">");
    return impl_->sp.IdToPiece(static_cast<int>(id));
}

std::string Tokenizer::word(int64_t id) const {
    std::string p = piece(id);
    if (p.rfind("\xe2\x96\x81", 0) == 0) p.erase(0, 3);
    return p;
}

std::optional<int64_t> Tokenizer::find_piece(std::string_view piece) const {
    if (!impl_) return std::nullopt;
    int id = impl_->sp.PieceToId(piece);
    // PieceToId answers unk_id for unknown pieces; only the unk piece itself may map there.
    if (id == impl_->sp.unk_id() && impl_->sp.IdToPiece(id) != piece) return std::nullopt;
    return id;
}

std::optional<int64_t> Tokenizer::find_word(std::string_view word) const {
    return find_piece("\xe2\x96\x81" + std::string(word));  // U+2581, SentencePiece's space marker
}

std::vector<int64_t> Tokenizer::encode(std::string_view text) const {
    if (!impl_) fail("cannot encode text: the model has no tokenizer.model");
    std::vector<int> ids;
    auto status = impl_->sp.Encode(text, &ids);
    if (!status.ok()) fail("tokenizer: cannot encode text: ", status.message());
    return {ids.begin(), ids.end()};
}

std::string Tokenizer::decode(const std::vector<int64_t>& ids) const {
    if (!impl_) {
        std::string out;
        for (int64_t id : ids) out += piece(id);
        return out;
    }
    std::vector<int> in;
    std::string out;
    for (int64_t id : ids) {
        if (id >= 0 && id < size()) {
            in.push_back(static_cast<int>(id));
            continue;
        }
        std::string text;
        impl_->sp.Decode(in, &text);
        out += text + piece(id);
        in.clear();
    }
    std::string text;
    impl_->sp.Decode(in, &text);
    return out + text;
}

int64_t Tokenizer::bos_id() const { return impl_ ? impl_->sp.bos_id() : 1; }
int64_t Tokenizer::eos_id() const { return impl_ ? impl_->sp.eos_id() : 2; }

std::string piece_escape_controls(std::string_view piece) {
    std::string out;
    for (unsigned char c : piece) {
        if (c == '\n') out += "\\n";
        else if (c == '\t') out += "\\t";
        else if (c < 0x20 || c == 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", c);
            out += buf;
        } else out += static_cast<char>(c);
    }
    return out;
}

}  // namespace interp::model
