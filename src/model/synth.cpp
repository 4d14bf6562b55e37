#include "src/model/synth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/hash.h"
#include "src/core/json-file.h"
#include "src/core/progress.h"
#include "src/core/safetensors.h"
#include "src/core/threads.h"
#include "src/model/checkpoint.h"
#include "src/model/neuron-id.h"
#include "src/model/synth-corpus.h"
#include "src/model/tokenizer.h"
#include "src/model/vocab-train.h"

namespace fs = std::filesystem;

namespace interp::model {

namespace {

// xoshiro256** seeded through splitmix64: fast, and every row of every tensor has its own stream,
// so any row can be regenerated alone and results do not depend on the thread count.
class Rng {
public:
    explicit Rng(uint64_t seed) {
        for (auto& s : s_) {
            seed += 0x9e3779b97f4a7c15ull;
            uint64_t z = seed;
            z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
            z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
            s = z ^ (z >> 31);
        }
    }
    uint64_t next() {
        const uint64_t result = rotl(s_[1] * 5, 7) * 9, t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

private:
    static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    uint64_t s_[4];
};

uint64_t tensor_seed(uint64_t seed, const std::string& name) {
    Hasher h;
    h.update(&seed, sizeof seed);
    h.update(name);
    return h.digest();
}

// Fills rows [row_begin, row_end) of a matrix with `cols` columns with mean + std * g, row r from
// its own stream. g is the sum of four uniforms, centred and scaled to unit variance: close to a
// normal (bounded at 3.5 sigma), and one 64-bit draw per value, which keeps the openvla-7b preset
// fast to write.
void random_rows(uint64_t seed, int64_t row_begin, int64_t row_end, int64_t cols, double mean, double std,
                 float* out) {
    const float scale = static_cast<float>(std * std::sqrt(3.0) / 65536.0), offset = static_cast<float>(mean);
    for (int64_t r = row_begin; r < row_end; ++r) {
        Rng rng(seed ^ (static_cast<uint64_t>(r) * 0xd1342543de82ef95ull));
        float* row = out + (r - row_begin) * cols;
        for (int64_t c = 0; c < cols; ++c) {
            const uint64_t x = rng.next();
            const int32_t sum = static_cast<int32_t>((x & 0xffff) + ((x >> 16) & 0xffff) + ((x >> 32) & 0xffff) +
                                                     (x >> 48)) - 2 * 65535;
            row[c] = offset + scale * static_cast<float>(sum);
        }
    }
}

struct TensorSpec {
    std::string name;  // without prefix
    std::vector<int64_t> shape;
    double mean = 0.0, std = 0.02;
};

uint64_t spec_bytes(const TensorSpec& s, DType dtype) {
    uint64_t n = dtype_size(dtype);
    for (int64_t dim : s.shape) n *= static_cast<uint64_t>(dim);
    return n;
}

std::string shard_name(int index, int count) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "model-%05d-of-%05d.safetensors", index + 1, count);
    return buf;
}

std::string dtype_torch_name(DType t) {
    switch (t) {
        case DType::BF16: return "bfloat16";
        case DType::F16: return "float16";
        default: return "float32";
    }
}

// Trains the BPE tokenizer (model/vocab-train.h: LLaMA's settings, the concept words as whole
// pieces) and returns the serialised model.
std::string train_tokenizer(const SynthParams& p) {
    VocabParams vocab;
    vocab.vocab_size = p.vocab;
    for (const auto& w : synth_concept_words()) vocab.user_symbols.push_back("\xe2\x96\x81" + w);  // U+2581: word start
    try {
        return vocab_train(synth_corpus(p.vocab, p.seed), vocab);
    } catch (const Error& e) {
        fail("synth: cannot train a tokenizer of ", p.vocab, " pieces: ", e.what(), " (try another --vocab)");
    }
}

void check_params(const SynthParams& p) {
    auto positive = [](int64_t v, const char* what) {
        if (v <= 0) fail("synth: ", what, " must be positive, not ", v);
    };
    positive(p.layers, "--layers");
    positive(p.d_model, "--d-model");
    positive(p.d_ff, "--d-ff");
    positive(p.n_heads, "--heads");
    const int64_t kv = p.n_kv_heads ? p.n_kv_heads : p.n_heads;
    if (p.d_model % p.n_heads != 0) fail("synth: --d-model ", p.d_model, " is not a multiple of --heads ", p.n_heads);
    if ((p.d_model / p.n_heads) % 2 != 0) fail("synth: head dimension ", p.d_model / p.n_heads, " must be even");
    if (kv <= 0 || p.n_heads % kv != 0) fail("synth: --heads ", p.n_heads, " is not a multiple of --kv-heads ", kv);
    if (p.vocab < 400) fail("synth: --vocab ", p.vocab, " is too small (byte fallback alone needs 259 pieces; use 400 or more)");
    if (!dtype_is_float_weight(p.dtype)) fail("synth: dtype must be f32, f16 or bf16");
    if (p.shards < 1) fail("synth: --shards must be at least 1");
    if (p.layout == SynthLayout::openvla) {
        if (p.towers.size() != 2) fail("synth: the openvla layout has two vision towers, not ", p.towers.size());
        for (const SynthTower& t : p.towers)
            if (t.width < 1 || t.heads < 1 || t.width % t.heads != 0 || t.depth < 2 || t.mlp < 1 || t.registers < 0)
                fail("synth: vision tower of width ", t.width, ", ", t.heads, " heads, depth ", t.depth,
                     ": needs heads dividing the width and at least 2 blocks");
    }
    for (const auto& plant : p.plants) {
        if (plant.layer < 0 || plant.layer >= p.layers)
            fail("synth: plant @", plant.layer, ":", plant.index, ": layer out of range [0, ", p.layers, ")");
        if (plant.index < 0 || plant.index >= p.d_ff)
            fail("synth: plant @", plant.layer, ":", plant.index, ": neuron out of range [0, ", p.d_ff, ")");
    }
    for (size_t i = 0; i < p.plants.size(); ++i)
        for (size_t j = 0; j < i; ++j)
            if (p.plants[i].layer == p.plants[j].layer && p.plants[i].index == p.plants[j].index)
                fail("synth: neuron ", p.plants[i].layer, ":", p.plants[i].index, " is planted twice");
}


// Trains the tokenizer into `dir`/tokenizer.model and loads it back; the concept words must each
// be one piece of it.
Tokenizer tokenizer_write(const SynthParams& p, const fs::path& dir) {
    if (!p.quiet) std::fprintf(stderr, "synth: training a %lld-piece BPE tokenizer on generated text\n", (long long)p.vocab);
    write_file_atomic((dir / "tokenizer.model").string(), train_tokenizer(p));
    Tokenizer tokenizer = Tokenizer::load((dir / "tokenizer.model").string());
    for (const auto& w : synth_concept_words())
        if (!tokenizer.find_word(w)) fail("synth: internal error: concept word '", w, "' is not one piece");
    return tokenizer;
}

// The token ids of each plant's words, which must be single pieces of the tokenizer.
std::vector<std::vector<int64_t>> plant_token_ids(const std::vector<Plant>& plants, const Tokenizer& tokenizer) {
    std::vector<std::vector<int64_t>> plant_ids;
    for (const auto& plant : plants) {
        std::vector<int64_t> ids;
        for (const auto& w : plant.words) {
            auto id = tokenizer.find_word(w);
            if (!id) id = tokenizer.find_piece(w);
            if (!id)
                fail("--plant: '", w, "' is not a single piece of the synthetic tokenizer (planted words such as ",
                     "up, down, left, right, forward, backward, lift, fast, open are)");
            ids.push_back(*id);
        }
        plant_ids.push_back(std::move(ids));
    }
    return plant_ids;
}

int64_t kv_heads(const SynthParams& p) { return p.n_kv_heads ? p.n_kv_heads : p.n_heads; }

// Every LLaMA tensor, in the order of a Hugging Face checkpoint, names without the prefix.
std::vector<TensorSpec> tensor_specs(const SynthParams& p) {
    const int64_t d = p.d_model, f = p.d_ff, rows = synth_vocab_rows(p), hd = d / p.n_heads, kv = kv_heads(p);
    std::vector<TensorSpec> specs;
    specs.push_back({"model.embed_tokens.weight", {rows, d}});
    for (int64_t l = 0; l < p.layers; ++l) {
        const std::string base = cat("model.layers.", l, ".");
        specs.push_back({base + "input_layernorm.weight", {d}, 1.0, 0.1});
        specs.push_back({base + "self_attn.q_proj.weight", {p.n_heads * hd, d}});
        specs.push_back({base + "self_attn.k_proj.weight", {kv * hd, d}});
        specs.push_back({base + "self_attn.v_proj.weight", {kv * hd, d}});
        specs.push_back({base + "self_attn.o_proj.weight", {d, p.n_heads * hd}});
        specs.push_back({base + "post_attention_layernorm.weight", {d}, 1.0, 0.1});
        specs.push_back({base + "mlp.gate_proj.weight", {f, d}});
        specs.push_back({base + "mlp.up_proj.weight", {f, d}});
        specs.push_back({base + "mlp.down_proj.weight", {d, f}});
    }
    specs.push_back({"model.norm.weight", {d}, 1.0, 0.1});
    if (!p.tie_embeddings) specs.push_back({"lm_head.weight", {rows, d}});
    return specs;
}

// The values of every tensor: seeded random rows, and in a planted layer's down_proj the planted
// columns, each pointing along the unembedding rows of its tokens as stored (after rounding to
// the dtype), so that the planted logits come out as intended from the file itself.
class TensorValues {
public:
    TensorValues(const SynthParams& p, const std::vector<std::vector<int64_t>>& plant_ids)
        : p_(p), plant_ids_(plant_ids),
          unembed_name_(p.tie_embeddings ? "model.embed_tokens.weight" : "lm_head.weight"),
          target_logit_(std::log(static_cast<double>(synth_vocab_rows(p))) + 10.0) {}

    // The f32 values of `s`, row-major; valid until the next call.
    const float* fill(const TensorSpec& s) {
        int64_t c = 1;  // every dimension after the first, as one row
        for (size_t i = 1; i < s.shape.size(); ++i) c *= s.shape[i];
        const int64_t r = s.shape[0];
        if (scratch_.size() < static_cast<size_t>(r * c)) scratch_.resize(static_cast<size_t>(r * c));
        float* values = scratch_.data();
        const uint64_t seed = tensor_seed(p_.seed, s.name);
        if (s.shape.size() == 1) {
            random_rows(seed, 0, 1, r, s.mean, s.std, values);
        } else {
            parallel_for(r, 64, thread_count(0), [&](int64_t b, int64_t e) {
                random_rows(seed, b, e, c, s.mean, s.std, values + b * c);
            });
        }
        for (size_t i = 0; i < p_.plants.size(); ++i)
            if (s.name == cat("model.layers.", p_.plants[i].layer, ".mlp.down_proj.weight")) plant_column(i, values);
        return values;
    }

private:
    // Column plants[i].index of a down_proj [d, d_ff]: the sum over the plant's tokens of
    // target_logit * u / |u|^2, u the token's unembedding row.
    void plant_column(size_t i, float* values) const {
        const int64_t d = p_.d_model, f = p_.d_ff;
        std::vector<double> v(d, 0.0);
        for (int64_t id : plant_ids_[i]) {
            const std::vector<float> u = unembed_row(id);
            double norm2 = 0;
            for (float x : u) norm2 += double(x) * x;
            for (int64_t k = 0; k < d; ++k) v[k] += target_logit_ * u[k] / norm2;
        }
        for (int64_t k = 0; k < d; ++k) values[k * f + p_.plants[i].index] = static_cast<float>(v[k]);
    }

    std::vector<float> unembed_row(int64_t id) const {
        const int64_t d = p_.d_model;
        std::vector<float> row(d);
        random_rows(tensor_seed(p_.seed, unembed_name_), id, id + 1, d, 0.0, 0.02, row.data());
        std::vector<uint8_t> stored(d * dtype_size(p_.dtype));
        convert_from_f32(p_.dtype, row.data(), stored.data(), d);
        convert_to_f32(p_.dtype, stored.data(), row.data(), d);
        return row;
    }

    const SynthParams& p_;
    const std::vector<std::vector<int64_t>>& plant_ids_;
    std::string unembed_name_;
    double target_logit_;
    std::vector<float> scratch_;  // reused across tensors
};

// The shard of each tensor: consecutive runs balanced by bytes. Shard s takes tensors until the
// running total passes (s+1)/shards of the whole, leaving at least one tensor for each later shard.
std::vector<int> shards_assign(const std::vector<TensorSpec>& specs, DType dtype, int shards) {
    if (static_cast<size_t>(shards) > specs.size())
        fail("synth: --shards ", shards, " exceeds the number of tensors (", specs.size(), ")");
    uint64_t total_bytes = 0, cumulative = 0;
    for (const auto& s : specs) total_bytes += spec_bytes(s, dtype);
    std::vector<int> shard_of(specs.size());
    for (size_t i = 0; i < specs.size(); ++i) {
        const int s = static_cast<int>(std::min<uint64_t>(shards - 1, cumulative * shards / std::max<uint64_t>(1, total_bytes)));
        shard_of[i] = std::max(s, shards - static_cast<int>(specs.size() - i));
        cumulative += spec_bytes(specs[i], dtype);
    }
    return shard_of;
}

constexpr int64_t kSynthImage = 224, kSynthPatch = 14;
const char* const kTowerPrefixes[2] = {"vision_backbone.featurizer.", "vision_backbone.fused_featurizer."};

// OpenVLA's vision backbone and projector under their real names: each tower's patch embedding,
// tokens, position embeddings, blocks (all of them, though the path reads up to the second-to-last)
// and final norm, SigLIP's attention-pool head where a tower has no class token, then the
// projector. Matrices are drawn with std 1/sqrt(inputs) and LayerScale near 0.5, so that every
// part changes the features (random weights at std 0.02 would leave attention uniform).
std::vector<TensorSpec> vision_specs(const SynthParams& p) {
    if (p.layout != SynthLayout::openvla) return {};
    std::vector<TensorSpec> specs;
    auto matrix = [&](const std::string& name, int64_t out, int64_t in) {
        specs.push_back({name, {out, in}, 0.0, 1.0 / std::sqrt(static_cast<double>(in))});
    };
    auto dense = [&](const std::string& name, int64_t out, int64_t in) {  // weight and bias
        matrix(name + ".weight", out, in);
        specs.push_back({name + ".bias", {out}, 0.0, 0.02});
    };
    auto norm = [&](const std::string& name, int64_t d) {
        specs.push_back({name + ".weight", {d}, 1.0, 0.1});
        specs.push_back({name + ".bias", {d}, 0.0, 0.02});
    };
    const int64_t grid = kSynthImage / kSynthPatch;
    int64_t fused = 0;
    for (size_t k = 0; k < p.towers.size(); ++k) {
        const SynthTower& t = p.towers[k];
        const std::string pre = kTowerPrefixes[k];
        const int64_t W = t.width;
        fused += W;
        if (t.class_token) specs.push_back({pre + "cls_token", {1, 1, W}, 0.0, 1.0});
        if (t.registers > 0) specs.push_back({pre + "reg_token", {1, t.registers, W}, 0.0, 1.0});
        specs.push_back({pre + "pos_embed", {1, grid * grid, W}, 0.0, 0.5});
        specs.push_back({pre + "patch_embed.proj.weight", {W, 3, kSynthPatch, kSynthPatch}, 0.0, 1.0 / std::sqrt(3.0 * kSynthPatch * kSynthPatch)});
        specs.push_back({pre + "patch_embed.proj.bias", {W}, 0.0, 0.02});
        for (int64_t b = 0; b < t.depth; ++b) {
            const std::string blk = cat(pre, "blocks.", b, ".");
            norm(blk + "norm1", W);
            dense(blk + "attn.qkv", 3 * W, W);
            dense(blk + "attn.proj", W, W);
            if (t.layer_scale) specs.push_back({blk + "ls1.scale_factor", {W}, 0.5, 0.2});
            norm(blk + "norm2", W);
            dense(blk + "mlp.fc1", t.mlp, W);
            dense(blk + "mlp.fc2", W, t.mlp);
            if (t.layer_scale) specs.push_back({blk + "ls2.scale_factor", {W}, 0.5, 0.2});
        }
        norm(pre + "norm", W);
        if (!t.class_token) {  // SigLIP's pooling head, which OpenVLA does not use
            specs.push_back({pre + "attn_pool.latent", {1, 1, W}, 0.0, 1.0});
            dense(pre + "attn_pool.q", W, W);
            dense(pre + "attn_pool.kv", 2 * W, W);
            dense(pre + "attn_pool.proj", W, W);
            norm(pre + "attn_pool.norm", W);
            dense(pre + "attn_pool.mlp.fc1", t.mlp, W);
            dense(pre + "attn_pool.mlp.fc2", W, t.mlp);
        }
    }
    dense("projector.fc1", 4 * fused, fused);
    dense("projector.fc2", p.d_model, 4 * fused);
    dense("projector.fc3", p.d_model, p.d_model);
    return specs;
}

// Writes the tensors into `dir`: model.safetensors, or shards (shards_assign) and
// model.safetensors.index.json; the vision towers and projector, if any, go into the last file.
void weights_write(const SynthParams& p, const std::vector<TensorSpec>& specs, TensorValues& values, const fs::path& dir) {
    const std::string prefix = p.layout == SynthLayout::openvla ? "language_model." : "";
    const std::vector<int> shard_of = shards_assign(specs, p.dtype, p.shards);
    const std::vector<TensorSpec> vision = vision_specs(p);
    uint64_t total_bytes = 0;
    for (const auto& s : specs) total_bytes += spec_bytes(s, p.dtype);
    for (const auto& s : vision) total_bytes += spec_bytes(s, p.dtype);
    Progress progress("synth", total_bytes, "MiB", 1 << 20, p.quiet);
    auto fill_for = [&](const TensorSpec& s) -> SafetensorsWriter::Fill {
        return [&, s](uint8_t* dst) {
            const int64_t r = s.shape[0], c = static_cast<int64_t>(spec_bytes(s, p.dtype) / dtype_size(p.dtype)) / r;
            const float* v = values.fill(s);
            const size_t esize = dtype_size(p.dtype);
            parallel_for(r, 64, thread_count(0), [&](int64_t b, int64_t e) {
                convert_from_f32(p.dtype, v + b * c, dst + b * c * esize, (e - b) * c);
            });
            progress.advance(spec_bytes(s, p.dtype));
        };
    };

    std::vector<SafetensorsWriter> writers(p.shards);
    std::vector<std::string> shard_names(p.shards);
    for (int s = 0; s < p.shards; ++s) {
        shard_names[s] = p.shards == 1 ? "model.safetensors" : shard_name(s, p.shards);
        writers[s].set_metadata("format", "pt");
    }
    nlohmann::ordered_json weight_map = nlohmann::ordered_json::object();
    for (size_t i = 0; i < specs.size(); ++i) {
        writers[shard_of[i]].add(prefix + specs[i].name, p.dtype, specs[i].shape, fill_for(specs[i]));
        weight_map[prefix + specs[i].name] = shard_names[shard_of[i]];
    }
    for (const TensorSpec& s : vision) {
        writers.back().add(s.name, p.dtype, s.shape, fill_for(s));
        weight_map[s.name] = shard_names.back();
    }
    for (int s = 0; s < p.shards; ++s) writers[s].write((dir / shard_names[s]).string());
    progress.finish();
    if (p.shards > 1) {
        uint64_t size = 0;
        for (const auto& w : writers) size += w.data_size();
        nlohmann::ordered_json index = {{"metadata", {{"total_size", size}}}, {"weight_map", weight_map}};
        json_write_file((dir / "model.safetensors.index.json").string(), index);
    }
}

// config.json, in the layout transformers (or OpenVLA's HF code) writes, with the plants under
// "interp_synthetic".
nlohmann::ordered_json config_json(const SynthParams& p, const std::vector<std::vector<int64_t>>& plant_ids) {
    const int64_t d = p.d_model, f = p.d_ff, rows = synth_vocab_rows(p);
    nlohmann::ordered_json llama = {
        {"model_type", "llama"},
        {"hidden_size", d},
        {"intermediate_size", f},
        {"num_hidden_layers", p.layers},
        {"num_attention_heads", p.n_heads},
        {"num_key_value_heads", kv_heads(p)},
        {"vocab_size", rows},
        {"max_position_embeddings", 2048},
        {"rms_norm_eps", 1e-5},
        {"rope_theta", 10000.0},
        {"hidden_act", "silu"},
        {"tie_word_embeddings", p.tie_embeddings},
        {"bos_token_id", 1},
        {"eos_token_id", 2},
        {"torch_dtype", dtype_torch_name(p.dtype)},
    };
    nlohmann::ordered_json plants = nlohmann::ordered_json::array();
    for (size_t i = 0; i < p.plants.size(); ++i)
        plants.push_back({{"words", p.plants[i].words},
                          {"token_ids", plant_ids[i]},
                          {"layer", p.plants[i].layer},
                          {"index", p.plants[i].index},
                          {"flat", p.plants[i].layer * f + p.plants[i].index}});
    nlohmann::ordered_json synthetic = {
        {"note", "synthetic checkpoint written by interp synth: seeded random weights with planted concept "
                 "neurons, not a trained model"},
        {"seed", p.seed},
        {"tokenizer_pieces", p.vocab},
        {"plants", plants},
    };
    nlohmann::ordered_json config;
    if (p.layout == SynthLayout::openvla) {
        const int dims = 7;
        config = {{"architectures", {"OpenVLAForActionPrediction"}},
                  {"model_type", "openvla"},
                  {"text_config", llama},
                  {"n_action_bins", 256},
                  {"use_fused_vision_backbone", true},
                  {"vision_backbone_id", "dinosiglip-vit-so-224px"},
                  {"image_resize_strategy", "resize-naive"},
                  {"image_sizes", {kSynthImage, kSynthImage}},
                  {"arch_specifier", "no-align+fused-gelu-mlp"},
                  {"pad_to_multiple_of", 64},
                  {"pad_token_id", p.vocab},
                  {"torch_dtype", dtype_torch_name(p.dtype)},
                  {"norm_stats",
                   {{"synthetic", {{"action", {{"q01", std::vector<double>(dims, -0.5)},
                                               {"q99", std::vector<double>(dims, 0.5)},
                                               {"mask", {true, true, true, true, true, true, false}}}}}}}}};
        nlohmann::ordered_json ids = nlohmann::ordered_json::array(), heads = nlohmann::ordered_json::array();
        bool named = true;
        for (size_t k = 0; k < p.towers.size(); ++k) {
            ids.push_back(p.towers[k].timm_id.empty() ? cat("interp_synthetic_tower_", k) : p.towers[k].timm_id);
            heads.push_back(p.towers[k].heads);
            named = named && !p.towers[k].timm_id.empty();
        }
        config["timm_model_ids"] = ids;
        if (!named) config["vision_heads"] = heads;  // the real towers' heads follow from their timm ids
    } else {
        config = llama;
        config["architectures"] = {"LlamaForCausalLM"};
    }
    config["interp_synthetic"] = synthetic;
    return config;
}

}  // namespace

std::vector<Plant> synth_parse_plants(const std::string& spec) {
    std::vector<Plant> plants;
    size_t start = 0;
    while (start <= spec.size()) {
        size_t comma = spec.find(',', start);
        std::string item = spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        start = comma == std::string::npos ? spec.size() + 1 : comma + 1;
        if (item.empty()) continue;
        auto bad = [&] { fail("--plant: '", item, "' is not WORD[+WORD...]@LAYER:NEURON (for example up@3:17)"); };
        const size_t at = item.find('@');
        if (at == std::string::npos || at == 0) bad();
        const auto neuron = neuron_id_parse(std::string_view(item).substr(at + 1));
        if (!neuron) bad();
        Plant plant;
        plant.layer = neuron->layer;
        plant.index = neuron->index;
        std::string words = item.substr(0, at);
        for (size_t w = 0; w <= words.size();) {
            size_t plus = words.find('+', w);
            std::string word = words.substr(w, plus == std::string::npos ? std::string::npos : plus - w);
            if (word.empty()) bad();
            plant.words.push_back(word);
            w = plus == std::string::npos ? words.size() + 1 : plus + 1;
        }
        plants.push_back(std::move(plant));
    }
    return plants;
}

SynthParams synth_preset(const std::string& name) {
    SynthParams p;
    if (name == "tiny") return p;
    if (name == "openvla-7b") {
        p.layers = 32;
        p.d_model = 4096;
        p.d_ff = 11008;
        p.n_heads = 32;
        p.vocab = 32000;
        p.dtype = DType::BF16;
        p.shards = 3;
        p.layout = SynthLayout::openvla;
        p.towers = {{1024, 24, 16, 4096, 4, true, true, "vit_large_patch14_reg4_dinov2.lvd142m"},
                    {1152, 27, 16, 4304, 0, false, false, "vit_so400m_patch14_siglip_224"}};
        return p;
    }
    fail("synth: unknown preset '", name, "' (known: tiny, openvla-7b)");
}

int64_t synth_vocab_rows(const SynthParams& p) {
    if (p.layout == SynthLayout::llama) return p.vocab;
    return (p.vocab + 1 + 63) / 64 * 64;  // a <PAD> row, then padding to a multiple of 64, as OpenVLA
}

void synth_write(const std::string& out_dir, const SynthParams& p, bool replace) {
    check_params(p);
    const fs::path out = fs::absolute(out_dir).lexically_normal();
    if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)) && !replace)
        fail(out_dir, ": exists and is not empty (pass --force to replace it)");
    AtomicFolder folder(out.string());
    const fs::path temp = folder.path();

    // Tokenizer first: plants name words, which must be single pieces of it.
    const Tokenizer tokenizer = tokenizer_write(p, temp);
    const std::vector<std::vector<int64_t>> plant_ids = plant_token_ids(p.plants, tokenizer);
    TensorValues values(p, plant_ids);
    weights_write(p, tensor_specs(p), values, temp);
    json_write_file((temp / "config.json").string(), config_json(p, plant_ids));

    // Check what was written by reading it back as any user would, then move it into place.
    Checkpoint check(temp.string());
    (void)check;
    folder.commit();
}

}  // namespace interp::model
