#include "src/model/gguf-model.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <regex>

#include "src/core/error.h"
#include "src/core/threads.h"
#include "src/model/engine.h"

namespace interp::model {

namespace {

struct NamePair {
    const char* hf;    // after "model.layers.N."
    const char* gguf;  // after "blk.N."
};
constexpr NamePair kLayerNames[] = {
    {"input_layernorm.weight", "attn_norm.weight"},    {"post_attention_layernorm.weight", "ffn_norm.weight"},
    {"self_attn.q_proj.weight", "attn_q.weight"},      {"self_attn.k_proj.weight", "attn_k.weight"},
    {"self_attn.v_proj.weight", "attn_v.weight"},      {"self_attn.o_proj.weight", "attn_output.weight"},
    {"self_attn.q_proj.bias", "attn_q.bias"},          {"self_attn.k_proj.bias", "attn_k.bias"},
    {"self_attn.v_proj.bias", "attn_v.bias"},          {"self_attn.o_proj.bias", "attn_output.bias"},
    {"mlp.gate_proj.weight", "ffn_gate.weight"},       {"mlp.up_proj.weight", "ffn_up.weight"},
    {"mlp.down_proj.weight", "ffn_down.weight"},       {"mlp.gate_proj.bias", "ffn_gate.bias"},
    {"mlp.up_proj.bias", "ffn_up.bias"},               {"mlp.down_proj.bias", "ffn_down.bias"},
};

// One per layer (an array) or one for all: the value for layer 0, refusing layers that differ.
int64_t per_layer(const GgufFile& f, const std::string& key, std::optional<int64_t> fallback = std::nullopt) {
    const GgufValue* v = f.find(key);
    if (!v) {
        if (fallback) return *fallback;
        fail(f.path(), ": no key '", key, "' (llama.cpp needs it)");
    }
    if (v->type != GgufValueType::array) {
        if (!v->is_integer()) fail(f.path(), ": ", key, " is a ", gguf_value_type_name(v->type), ", not an integer");
        return v->i;
    }
    if (v->ints.empty()) fail(f.path(), ": ", key, " is an empty array");
    for (size_t l = 1; l < v->ints.size(); ++l)
        if (v->ints[l] != v->ints[0])
            fail(f.path(), ": ", key, " differs between layers (", v->ints[0], " for layer 0, ", v->ints[l], " for layer ", l,
                 "): interp's engine takes one value for every layer");
    return v->ints[0];
}

int64_t positive(const GgufFile& f, const std::string& key, int64_t v, int64_t most = int64_t{1} << 31) {
    if (v <= 0 || v > most) fail(f.path(), ": ", key, " is ", v, " (expected 1 to ", most, ")");
    return v;
}

// Rows h·hd + 2i + j of llama.cpp's order are rows h·hd + j·hd/2 + i of transformers'.
int64_t hf_row(int64_t gguf_row, int64_t hd) {
    const int64_t h = gguf_row / hd, r = gguf_row % hd;
    return h * hd + (r % 2) * (hd / 2) + r / 2;
}

}  // namespace

std::string gguf_tensor_name(const std::string& hf) {
    if (hf == "model.embed_tokens.weight") return "token_embd.weight";
    if (hf == "model.norm.weight") return "output_norm.weight";
    if (hf == "lm_head.weight") return "output.weight";
    static const std::regex layer(R"(model\.layers\.(\d+)\.(.+))");
    std::smatch m;
    if (!std::regex_match(hf, m, layer)) return "";
    for (const NamePair& p : kLayerNames)
        if (m[2] == p.hf) return "blk." + m[1].str() + "." + p.gguf;
    return "";
}

namespace {

struct FileTypeInfo {
    GgufFileType type;
    std::string_view name;
    uint32_t llama_ftype;  // general.file_type: llama.cpp's LLAMA_FTYPE_* number
};
constexpr FileTypeInfo kFileTypes[] = {
    {GgufFileType::f32, "f32", 0}, {GgufFileType::f16, "f16", 1},   {GgufFileType::bf16, "bf16", 32},
    {GgufFileType::q8_0, "q8_0", 7}, {GgufFileType::q6_k, "q6_k", 18}, {GgufFileType::q4_k_m, "q4_k_m", 15},
};

// llama.cpp's use_more_bits: the layers whose attn_v and ffn_down Q4_K_M keeps at Q6_K.
bool more_bits(int64_t layer, int64_t n_layers) {
    return layer < n_layers / 8 || layer >= 7 * n_layers / 8 || (layer - n_layers / 8) % 3 == 2;
}

// The factors llama.cpp's converter writes as rope_freqs.weight for llama 3 scaling: per frequency,
// the unscaled one over the scaled one, as the engine computes both.
std::vector<float> llama3_rope_factors(const LlamaConfig& c) {
    LlamaConfig plain = c;
    plain.rope_scaling = RopeScaling{};
    const std::vector<double> scaled = rope_frequencies(c, 1), unscaled = rope_frequencies(plain, 1);
    std::vector<float> factors(scaled.size());
    for (size_t i = 0; i < scaled.size(); ++i) factors[i] = static_cast<float>(unscaled[i] / scaled[i]);
    return factors;
}

}  // namespace

std::optional<GgufFileType> gguf_file_type(std::string_view name) {
    for (const FileTypeInfo& t : kFileTypes)
        if (t.name == name) return t.type;
    return std::nullopt;
}

DType gguf_weight_type(GgufFileType type, const std::string& name, int64_t n_layers, int64_t cols) {
    DType t = DType::F32;
    switch (type) {
        case GgufFileType::f32: t = DType::F32; break;
        case GgufFileType::f16: t = DType::F16; break;
        case GgufFileType::bf16: t = DType::BF16; break;
        case GgufFileType::q8_0: t = DType::Q8_0; break;
        case GgufFileType::q6_k: t = DType::Q6_K; break;
        case GgufFileType::q4_k_m: {
            t = DType::Q4_K;
            int64_t layer = -1;
            if (name.rfind("blk.", 0) == 0) layer = std::stoll(name.substr(4));
            const bool v_or_down = name.find(".attn_v.") != std::string::npos || name.find(".ffn_down.") != std::string::npos;
            if (name == "output.weight" || (v_or_down && more_bits(layer, n_layers))) t = DType::Q6_K;
            break;
        }
    }
    if (cols % dtype_block(t) == 0) return t;
    return cols % 32 == 0 ? DType::Q8_0 : DType::F16;
}

LlamaConfig gguf_llama_config(const GgufFile& f) {
    const std::string arch = f.string("general.architecture");
    if (arch != "llama") fail(f.path(), ": general.architecture is '", arch, "': interp reads LLaMA models ('llama')");
    LlamaConfig c;
    c.architecture = "llama (GGUF)";
    c.rope_interleaved = true;
    c.n_layers = positive(f, "llama.block_count", f.integer("llama.block_count"), 1 << 16);
    c.d_model = positive(f, "llama.embedding_length", f.integer("llama.embedding_length"));
    c.d_ff = positive(f, "llama.feed_forward_length", per_layer(f, "llama.feed_forward_length"));
    c.n_heads = positive(f, "llama.attention.head_count", per_layer(f, "llama.attention.head_count"), c.d_model);
    c.n_kv_heads = positive(f, "llama.attention.head_count_kv", per_layer(f, "llama.attention.head_count_kv", c.n_heads), c.n_heads);
    if (c.n_heads % c.n_kv_heads != 0)
        fail(f.path(), ": llama.attention.head_count ", c.n_heads, " is not a multiple of llama.attention.head_count_kv ", c.n_kv_heads);
    const int64_t dim = f.integer_or("llama.rope.dimension_count").value_or(c.d_model / c.n_heads);
    c.head_dim = positive(f, "llama.attention.key_length", f.integer_or("llama.attention.key_length").value_or(dim), 1 << 16);
    if (dim != c.head_dim)
        c.forward_refusal = cat(f.path(), ": llama.rope.dimension_count ", dim, " rotates part of a head of ", c.head_dim,
                                ": interp's engine rotates whole heads");
    if (c.head_dim % 2 != 0) fail(f.path(), ": a head of ", c.head_dim, " dimensions cannot be rotated in pairs");
    if (const auto v = f.integer_or("llama.attention.value_length"); v && *v != c.head_dim)
        fail(f.path(), ": llama.attention.value_length ", *v, " differs from the key length ", c.head_dim);
    c.max_positions = positive(f, "llama.context_length", f.integer_or("llama.context_length").value_or(2048));
    c.rms_norm_eps = f.number_or("llama.attention.layer_norm_rms_epsilon").value_or(1e-5);
    if (!(c.rms_norm_eps > 0 && c.rms_norm_eps < 1))
        fail(f.path(), ": llama.attention.layer_norm_rms_epsilon is ", c.rms_norm_eps, " (expected in (0, 1))");
    c.rope_theta = f.number_or("llama.rope.freq_base").value_or(10000.0);
    if (!(c.rope_theta > 0)) fail(f.path(), ": llama.rope.freq_base is ", c.rope_theta);
    const std::string scaling = f.find("llama.rope.scaling.type") ? f.string("llama.rope.scaling.type") : "none";
    if (scaling == "linear") {
        c.rope_scaling.type = RopeScalingType::linear;
        c.rope_scaling.factor = f.number("llama.rope.scaling.factor");
        if (!(c.rope_scaling.factor >= 1)) fail(f.path(), ": llama.rope.scaling.factor is ", c.rope_scaling.factor, " (expected ≥ 1)");
    } else if (scaling != "none") {
        c.forward_refusal = cat(f.path(), ": llama.rope.scaling.type '", scaling, "' is not computed by interp's engine (none and linear are)");
    }
    if (const GgufTensor* t = f.tensor("rope_freqs.weight")) {  // llama 3's scaling, as factors per frequency
        if (t->type != GgmlType::F32 || t->ne.size() != 1 || t->ne[0] != c.head_dim / 2)
            fail(f.path(), ": tensor 'rope_freqs.weight' is not F32 [", c.head_dim / 2, "] (one factor per rotated pair)");
        c.rope_freq_factors.resize(c.head_dim / 2);
        for (int64_t i = 0; i < c.head_dim / 2; ++i) {
            float v;
            std::memcpy(&v, t->data + 4 * i, 4);
            if (!(v > 0) || !std::isfinite(v)) fail(f.path(), ": tensor 'rope_freqs.weight' holds ", v, " at ", i, " (factors are positive)");
            c.rope_freq_factors[i] = v;
        }
    }
    c.tie_embeddings = f.tensor("output.weight") == nullptr;
    c.attention_bias = f.tensor("blk.0.attn_q.bias") != nullptr;
    c.mlp_bias = f.tensor("blk.0.ffn_up.bias") != nullptr;
    const GgufTensor* embed = f.tensor("token_embd.weight");
    if (!embed) fail(f.path(), ": missing tensor 'token_embd.weight'");
    if (embed->ne.size() != 2) fail(f.path(), ": tensor 'token_embd.weight' has ", embed->ne.size(), " dimensions, expected 2");
    c.vocab_size = embed->ne[1];
    return c;
}

Tokenizer gguf_tokenizer(const GgufFile& f, int64_t vocab_rows) {
    if (const GgufValue* own = f.find("interp.tokenizer.model"); own && own->type == GgufValueType::array && own->element == GgufValueType::u8) {
        const std::string bytes(own->ints.begin(), own->ints.end());
        Tokenizer t = Tokenizer::from_serialized(bytes, f.path() + " (interp.tokenizer.model)");
        if (t.size() > vocab_rows) fail(f.path(), ": interp.tokenizer.model has ", t.size(), " pieces, but token_embd.weight only ", vocab_rows, " rows");
        return t;
    }
    const GgufValue* tokens = f.find("tokenizer.ggml.tokens");
    if (!tokens) return Tokenizer();
    const std::string model = f.find("tokenizer.ggml.model") ? f.string("tokenizer.ggml.model") : "llama";
    if (model != "llama")
        fail(f.path(), ": tokenizer.ggml.model is '", model, "': interp reads SentencePiece vocabularies ('llama')");
    if (tokens->type != GgufValueType::array || tokens->element != GgufValueType::string)
        fail(f.path(), ": tokenizer.ggml.tokens is not an array of strings");
    const size_t n = tokens->strings.size();
    if (static_cast<int64_t>(n) > vocab_rows)
        fail(f.path(), ": tokenizer.ggml.tokens has ", n, " pieces, but token_embd.weight only ", vocab_rows, " rows");
    const GgufValue* scores = f.find("tokenizer.ggml.scores");
    const GgufValue* types = f.find("tokenizer.ggml.token_type");
    if (scores && (scores->type != GgufValueType::array || scores->floats.size() != n))
        fail(f.path(), ": tokenizer.ggml.scores is not one float per piece (", n, ")");
    if (types && (types->type != GgufValueType::array || types->ints.size() != n))
        fail(f.path(), ": tokenizer.ggml.token_type is not one integer per piece (", n, ")");
    std::vector<TokenizerPiece> pieces(n);
    for (size_t i = 0; i < n; ++i) {
        pieces[i].piece = tokens->strings[i];
        pieces[i].score = scores ? static_cast<float>(scores->floats[i]) : 0.0f;
        const int64_t t = types ? types->ints[i] : int64_t{TokenizerPiece::normal};
        if (t < TokenizerPiece::normal || t > TokenizerPiece::byte)
            fail(f.path(), ": tokenizer.ggml.token_type[", i, "] is ", t, " (1 to 6)");
        pieces[i].type = static_cast<int32_t>(t);
    }
    TokenizerSpec spec;
    const auto id = [&](const char* key, int64_t fallback) {
        const int64_t v = f.integer_or(key).value_or(fallback);
        if (v >= static_cast<int64_t>(n)) fail(f.path(), ": ", key, " is ", v, ", past the vocabulary's ", n, " pieces");
        return v;
    };
    spec.bos_id = id("tokenizer.ggml.bos_token_id", 1);
    spec.eos_id = id("tokenizer.ggml.eos_token_id", 2);
    spec.unk_id = id("tokenizer.ggml.unknown_token_id", 0);
    spec.pad_id = f.find("tokenizer.ggml.padding_token_id") ? id("tokenizer.ggml.padding_token_id", -1) : -1;
    if (spec.pad_id == spec.unk_id || spec.pad_id == spec.bos_id || spec.pad_id == spec.eos_id) spec.pad_id = -1;
    spec.add_dummy_prefix = f.integer_or("tokenizer.ggml.add_space_prefix").value_or(1) != 0;
    for (const TokenizerPiece& p : pieces) spec.byte_fallback = spec.byte_fallback || p.type == TokenizerPiece::byte;
    // SentencePiece wants the unknown piece typed so, and the special ids of control pieces.
    pieces[spec.unk_id].type = TokenizerPiece::unknown;
    return Tokenizer::from_pieces(pieces, spec, f.path());
}

int checkpoint_write_gguf(const Checkpoint& ck, GgufFileType type, const std::string& path, const std::string& provenance, bool quiet) {
    const LlamaConfig& c = ck.config();
    // What interp's forward pass would refuse (a rope type, quantized weights, partial rotary, an
    // unread tensor) would otherwise be dropped from the file without a word: llama.cpp would then
    // compute another model under this one's fingerprint.
    if (!ck.forward_refusal().empty()) fail(ck.forward_refusal(), "; not converted");
    if (c.activation != Activation::silu)
        fail(ck.dir(), ": hidden_act ", activation_name(c.activation), ": llama.cpp's LLaMA computes silu only");
    if (c.rope_scaling.type == RopeScalingType::dynamic)
        fail(ck.dir(), ": rope_scaling dynamic is not converted (llama.cpp's LLaMA has no dynamic NTK; none, linear and llama3 are)");
    // A GGUF source (requantised or dequantised) is in llama.cpp's order already, and came from
    // the checkpoint its own interp.source_fingerprint names, if interp wrote it.
    const bool from_gguf = ck.gguf();
    const std::string source = from_gguf && !ck.source_fingerprint().empty() ? ck.source_fingerprint() : ck.fingerprint();
    if (!ck.tokenizer().available()) fail(ck.dir(), ": no tokenizer.model: llama.cpp needs the vocabulary in the file");

    GgufWriter w;
    w.set_string("general.architecture", "llama");
    w.set_string("general.name", std::filesystem::path(ck.dir()).lexically_normal().filename().string());
    for (const FileTypeInfo& t : kFileTypes)
        if (t.type == type) w.set_u32("general.file_type", t.llama_ftype);
    if (type == GgufFileType::q8_0 || type == GgufFileType::q6_k || type == GgufFileType::q4_k_m)
        w.set_u32("general.quantization_version", 2);
    w.set_u32("llama.context_length", static_cast<uint32_t>(c.max_positions));
    w.set_u32("llama.embedding_length", static_cast<uint32_t>(c.d_model));
    w.set_u32("llama.block_count", static_cast<uint32_t>(c.n_layers));
    w.set_u32("llama.feed_forward_length", static_cast<uint32_t>(c.d_ff));
    w.set_u32("llama.attention.head_count", static_cast<uint32_t>(c.n_heads));
    w.set_u32("llama.attention.head_count_kv", static_cast<uint32_t>(c.n_kv_heads));
    w.set_f32("llama.attention.layer_norm_rms_epsilon", static_cast<float>(c.rms_norm_eps));
    w.set_f32("llama.rope.freq_base", static_cast<float>(c.rope_theta));
    w.set_u32("llama.rope.dimension_count", static_cast<uint32_t>(c.head_dim));
    if (c.head_dim * c.n_heads != c.d_model) {
        w.set_u32("llama.attention.key_length", static_cast<uint32_t>(c.head_dim));
        w.set_u32("llama.attention.value_length", static_cast<uint32_t>(c.head_dim));
    }
    w.set_u32("llama.vocab_size", static_cast<uint32_t>(c.vocab_size));
    if (c.rope_scaling.type == RopeScalingType::linear) {
        w.set_string("llama.rope.scaling.type", "linear");
        w.set_f32("llama.rope.scaling.factor", static_cast<float>(c.rope_scaling.factor));
    }

    // The vocabulary, padded to the embedding's rows as llama.cpp's converter pads it.
    const std::vector<TokenizerPiece> pieces = ck.tokenizer().pieces();
    const TokenizerSpec spec = ck.tokenizer().spec();
    GgufValue tokens, scores, types;
    tokens.type = scores.type = types.type = GgufValueType::array;
    tokens.element = GgufValueType::string, scores.element = GgufValueType::f32, types.element = GgufValueType::i32;
    for (const TokenizerPiece& p : pieces) {
        tokens.strings.push_back(p.piece);
        scores.floats.push_back(p.score);
        types.ints.push_back(p.type);
    }
    for (int64_t id = static_cast<int64_t>(pieces.size()); id < c.vocab_size; ++id) {
        tokens.strings.push_back(cat("[PAD", id, "]"));
        scores.floats.push_back(-1000.0);
        types.ints.push_back(TokenizerPiece::unused);
    }
    w.set_string("tokenizer.ggml.model", "llama");
    w.set("tokenizer.ggml.tokens", std::move(tokens));
    w.set("tokenizer.ggml.scores", std::move(scores));
    w.set("tokenizer.ggml.token_type", std::move(types));
    w.set_u32("tokenizer.ggml.bos_token_id", static_cast<uint32_t>(spec.bos_id));
    w.set_u32("tokenizer.ggml.eos_token_id", static_cast<uint32_t>(spec.eos_id));
    w.set_u32("tokenizer.ggml.unknown_token_id", static_cast<uint32_t>(spec.unk_id));
    if (spec.pad_id >= 0) w.set_u32("tokenizer.ggml.padding_token_id", static_cast<uint32_t>(spec.pad_id));
    w.set_bool("tokenizer.ggml.add_bos_token", true);
    w.set_bool("tokenizer.ggml.add_eos_token", false);
    if (!spec.add_dummy_prefix) w.set_bool("tokenizer.ggml.add_space_prefix", false);
    // The tokenizer.model itself, so that interp reads the file back tokenizing as the checkpoint
    // does (llama.cpp tokenizes from tokenizer.ggml.* and ignores it).
    GgufValue model;
    model.type = GgufValueType::array;
    model.element = GgufValueType::u8;
    for (const unsigned char b : ck.tokenizer().serialized()) model.ints.push_back(b);
    w.set("interp.tokenizer.model", std::move(model));
    w.set_string("interp.source_fingerprint", source);
    if (!provenance.empty()) w.set_string("interp.provenance", provenance);

    std::vector<float> factors(c.rope_freq_factors.begin(), c.rope_freq_factors.end());
    if (c.rope_scaling.type == RopeScalingType::llama3) factors = llama3_rope_factors(c);
    if (!factors.empty())
        w.add("rope_freqs.weight", GgmlType::F32, {c.head_dim / 2}, [factors](uint8_t* dst) {
            std::memcpy(dst, factors.data(), factors.size() * 4);
        });
    int fell_back = 0;
    for (const WeightView* v : ck.weights()) {
        const std::string hf = v->name.substr(ck.prefix().size());
        const std::string name = gguf_tensor_name(hf);
        if (name.empty()) fail(ck.dir(), ": tensor '", v->name, "' has no llama.cpp name");
        const bool matrix = v->shape.size() == 2;
        DType out = DType::F32;  // norms and biases stay F32, as llama.cpp keeps them
        if (matrix) {
            out = gguf_weight_type(type, name, c.n_layers, v->cols());
            if (out != gguf_weight_type(type, name, c.n_layers, 256 * 32)) ++fell_back;  // what whole blocks would get
        }
        // q and k rows into llama.cpp's order (their biases too).
        const bool permute = !from_gguf && (hf.find("self_attn.q_proj.") != std::string::npos || hf.find("self_attn.k_proj.") != std::string::npos);
        std::vector<int64_t> ne(v->shape.rbegin(), v->shape.rend());
        const GgmlType ggml = ggml_type(out);
        const int64_t hd = c.head_dim;
        w.add(name, ggml, ne, [v, out, permute, matrix, hd](uint8_t* dst) {
            const int64_t rows = matrix ? v->rows() : 1, cols = matrix ? v->cols() : v->rows();
            if (!matrix) {  // a vector: one row, permuted element by element
                std::vector<float> row(cols), all(cols);
                v->column_to_f32(0, all.data());
                for (int64_t i = 0; i < cols; ++i) row[i] = all[permute ? hf_row(i, hd) : i];
                convert_from_f32(out, row.data(), dst, cols);
                return;
            }
            const uint64_t row_bytes = dtype_bytes(out, cols);
            parallel_for(rows, 64, thread_count(0), [&](int64_t b, int64_t e) {  // quantising is the slow part
                std::vector<float> one(cols);
                for (int64_t r = b; r < e; ++r) {
                    v->row_to_f32(permute ? hf_row(r, hd) : r, one.data());
                    convert_from_f32(out, one.data(), dst + r * row_bytes, cols);
                }
            });
        });
    }
    w.write(path, quiet ? "" : "convert");
    return fell_back;
}

int control_vector_write(const Checkpoint& ck, const std::vector<NeuronId>& neurons, float alpha, const std::string& path,
                         const std::string& provenance) {
    const LlamaConfig& c = ck.config();
    std::map<int64_t, std::vector<float>> directions;
    std::vector<float> v(c.d_model);
    for (const NeuronId& n : neurons) {
        if (n.layer < 0 || n.layer >= c.n_layers || n.index < 0 || n.index >= c.d_ff)
            fail("export-cvector: neuron L", n.layer, ":", n.index, " is not in ", ck.dir());
        if (n.layer == 0)
            fail("export-cvector: neuron L0:", n.index, " is in layer 0, whose output llama.cpp's control vectors cannot steer "
                 "(direction.0 is never applied): drop it from the set");
        ck.layer(n.layer, LayerWeight::down_proj).column_to_f32(n.index, v.data());
        std::vector<float>& d = directions[n.layer];
        d.resize(c.d_model, 0.0f);
        for (int64_t i = 0; i < c.d_model; ++i) d[i] += alpha * v[i];
    }
    GgufWriter w;
    w.set_string("general.architecture", "controlvector");
    w.set_string("controlvector.model_hint", "llama");
    w.set_i32("controlvector.layer_count", static_cast<int32_t>(directions.size()));
    w.set_string("interp.source_fingerprint", ck.fingerprint());
    if (!provenance.empty()) w.set_string("interp.provenance", provenance);
    for (const auto& [layer, d] : directions)
        w.add(cat("direction.", layer), GgmlType::F32, {c.d_model}, [d = d](uint8_t* dst) { std::memcpy(dst, d.data(), d.size() * 4); });
    w.write(path);
    return static_cast<int>(directions.size());
}

}  // namespace interp::model
