#include "src/model/tokenizer.h"

#include <cstdio>
#include <cstring>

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

namespace {

// SentencePiece's ModelProto in protobuf's wire format, field by field (sentencepiece_model.proto):
// ModelProto { repeated SentencePiece pieces = 1; TrainerSpec trainer_spec = 2; NormalizerSpec
// normalizer_spec = 3; }, SentencePiece { piece = 1; score = 2 (float); type = 3 }.
class Proto {
public:
    void varint(uint32_t field, uint64_t v) {
        key(field, 0);
        raw_varint(v);
    }
    void int32(uint32_t field, int64_t v) { varint(field, static_cast<uint64_t>(v)); }  // negatives: 10 bytes, as protobuf writes them
    void fixed32(uint32_t field, float f) {
        key(field, 5);
        char b[4];
        std::memcpy(b, &f, 4);
        out_.append(b, 4);
    }
    void bytes(uint32_t field, std::string_view s) {
        key(field, 2);
        raw_varint(s.size());
        out_.append(s);
    }
    const std::string& str() const { return out_; }

private:
    void key(uint32_t field, int wire) { raw_varint(static_cast<uint64_t>(field) << 3 | wire); }
    void raw_varint(uint64_t v) {
        do {
            uint8_t b = v & 0x7f;
            v >>= 7;
            if (v) b |= 0x80;
            out_.push_back(static_cast<char>(b));
        } while (v);
    }
    std::string out_;
};

}  // namespace

Tokenizer Tokenizer::from_pieces(const std::vector<TokenizerPiece>& pieces, const TokenizerSpec& spec, const std::string& source) {
    Proto model;
    for (const TokenizerPiece& p : pieces) {
        Proto piece;
        piece.bytes(1, p.piece);
        piece.fixed32(2, p.score);
        piece.varint(3, static_cast<uint64_t>(p.type));
        model.bytes(1, piece.str());
    }
    Proto trainer;
    trainer.varint(3, 2);  // model_type: BPE
    trainer.varint(4, pieces.size());
    trainer.varint(35, spec.byte_fallback);
    trainer.int32(40, spec.unk_id);
    trainer.int32(41, spec.bos_id);
    trainer.int32(42, spec.eos_id);
    trainer.int32(43, spec.pad_id);
    model.bytes(2, trainer.str());
    Proto normalizer;
    normalizer.bytes(1, "identity");
    normalizer.varint(3, spec.add_dummy_prefix);
    normalizer.varint(4, 0);  // remove_extra_whitespaces: off, as LLaMA's tokenizer.model has it
    normalizer.varint(5, 1);  // escape_whitespaces: spaces become ▁
    model.bytes(3, normalizer.str());
    Tokenizer t;
    t.impl_ = std::make_unique<Impl>();
    const auto status = t.impl_->sp.LoadFromSerializedProto(model.str());
    if (!status.ok()) fail(source, ": its vocabulary is not a SentencePiece model: ", status.message());
    return t;
}

std::string Tokenizer::serialized() const {
    if (!impl_) return {};
    const auto bytes = impl_->sp.serialized_model_proto();
    return std::string(bytes.data(), bytes.size());
}

Tokenizer Tokenizer::from_serialized(const std::string& bytes, const std::string& source) {
    Tokenizer t;
    t.impl_ = std::make_unique<Impl>();
    const auto status = t.impl_->sp.LoadFromSerializedProto(bytes);
    if (!status.ok()) fail(source, ": not a SentencePiece model: ", status.message());
    return t;
}

namespace {

// The types of a ModelProto's pieces, read from its wire format (the public API tells unknown,
// control, unused and byte pieces apart, but not user-defined ones).
std::vector<int32_t> piece_types(std::string_view proto) {
    std::vector<int32_t> types;
    size_t at = 0;
    const auto varint = [&](std::string_view s, size_t& i) {
        uint64_t v = 0;
        for (int shift = 0; i < s.size() && shift < 64; shift += 7) {
            const auto b = static_cast<uint8_t>(s[i++]);
            v |= static_cast<uint64_t>(b & 0x7f) << shift;
            if (!(b & 0x80)) break;
        }
        return v;
    };
    const auto skip = [&](std::string_view s, size_t& i, int wire) {
        if (wire == 0) varint(s, i);
        else if (wire == 1) i += 8;
        else if (wire == 5) i += 4;
        else if (wire == 2) i += varint(s, i);
        else i = s.size();
    };
    while (at < proto.size()) {
        const uint64_t key = varint(proto, at);
        if ((key >> 3) != 1 || (key & 7) != 2) {
            skip(proto, at, static_cast<int>(key & 7));
            continue;
        }
        const size_t n = varint(proto, at);
        const std::string_view piece = proto.substr(at, std::min(n, proto.size() - at));
        at += n;
        int32_t type = TokenizerPiece::normal;
        for (size_t i = 0; i < piece.size();) {
            const uint64_t k = varint(piece, i);
            if ((k >> 3) == 3 && (k & 7) == 0) type = static_cast<int32_t>(varint(piece, i));
            else skip(piece, i, static_cast<int>(k & 7));
        }
        types.push_back(type);
    }
    return types;
}

}  // namespace

std::vector<TokenizerPiece> Tokenizer::pieces() const {
    std::vector<TokenizerPiece> out;
    if (!impl_) return out;
    const std::vector<int32_t> types = piece_types(serialized());
    for (int id = 0; id < static_cast<int>(size()); ++id) {
        const int32_t type = static_cast<size_t>(id) < types.size() ? types[id] : TokenizerPiece::normal;
        out.push_back({impl_->sp.IdToPiece(id), impl_->sp.GetScore(id), type});
    }
    return out;
}

TokenizerSpec Tokenizer::spec() const {
    TokenizerSpec s;
    if (!impl_) return s;
    s.bos_id = impl_->sp.bos_id(), s.eos_id = impl_->sp.eos_id(), s.unk_id = impl_->sp.unk_id(), s.pad_id = impl_->sp.pad_id();
    // The model's specs are not in the public headers: read them from what it does. A dummy
    // prefix makes "a" start with the word marker; byte fallback needs the 256 byte pieces.
    std::vector<std::string> a;
    s.add_dummy_prefix = impl_->sp.Encode("a", &a).ok() && !a.empty() && a[0].rfind("\xe2\x96\x81", 0) == 0;
    s.byte_fallback = false;
    for (int id = 0; id < static_cast<int>(size()) && !s.byte_fallback; ++id) s.byte_fallback = impl_->sp.IsByte(id);
    return s;
}

bool Tokenizer::available() const { return impl_ != nullptr; }
int64_t Tokenizer::size() const { return impl_ ? impl_->sp.GetPieceSize() : 0; }

std::string Tokenizer::piece(int64_t id) const {
    if (!impl_) return cat("<", id, ">");
    if (id < 0 || id >= size()) return cat("<pad:", id, ">");
    return impl_->sp.IdToPiece(static_cast<int>(id));
}

std::string without_word_marker(std::string_view piece) {
    return std::string(piece.rfind("\xe2\x96\x81", 0) == 0 ? piece.substr(3) : piece);
}

std::string Tokenizer::word(int64_t id) const { return without_word_marker(piece(id)); }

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
