#include "src/model/checkpoint.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <unordered_map>

#include "src/core/error.h"
#include "src/core/hash.h"
#include "src/core/json-file.h"
#include "src/core/mapped-file.h"
#include "src/core/safetensors.h"
#include "src/model/gguf-model.h"

namespace fs = std::filesystem;

namespace interp::model {

namespace {

constexpr std::array<LayerWeight, 9> kLayerWeights = {
    LayerWeight::attn_norm, LayerWeight::q_proj,    LayerWeight::k_proj,
    LayerWeight::v_proj,    LayerWeight::o_proj,    LayerWeight::ffn_norm,
    LayerWeight::gate_proj, LayerWeight::up_proj,   LayerWeight::down_proj};

std::vector<int64_t> expected_shape(const LlamaConfig& c, LayerWeight w) {
    const int64_t q = c.n_heads * c.head_dim, kv = c.n_kv_heads * c.head_dim;
    switch (w) {
        case LayerWeight::attn_norm:
        case LayerWeight::ffn_norm: return {c.d_model};
        case LayerWeight::q_proj: return {q, c.d_model};
        case LayerWeight::k_proj:
        case LayerWeight::v_proj: return {kv, c.d_model};
        case LayerWeight::o_proj: return {c.d_model, q};
        case LayerWeight::gate_proj:
        case LayerWeight::up_proj: return {c.d_ff, c.d_model};
        case LayerWeight::down_proj: return {c.d_model, c.d_ff};
    }
    return {};
}

bool has_bias(const LlamaConfig& c, LayerWeight w) {
    switch (w) {
        case LayerWeight::q_proj:
        case LayerWeight::k_proj:
        case LayerWeight::v_proj:
        case LayerWeight::o_proj: return c.attention_bias;
        case LayerWeight::gate_proj:
        case LayerWeight::up_proj:
        case LayerWeight::down_proj: return c.mlp_bias;
        default: return false;
    }
}

struct Located {
    const SafetensorsFile* file;
    const TensorInfo* info;
};

}  // namespace

const char* layer_weight_name(LayerWeight w) {
    switch (w) {
        case LayerWeight::attn_norm: return "input_layernorm";
        case LayerWeight::q_proj: return "self_attn.q_proj";
        case LayerWeight::k_proj: return "self_attn.k_proj";
        case LayerWeight::v_proj: return "self_attn.v_proj";
        case LayerWeight::o_proj: return "self_attn.o_proj";
        case LayerWeight::ffn_norm: return "post_attention_layernorm";
        case LayerWeight::gate_proj: return "mlp.gate_proj";
        case LayerWeight::up_proj: return "mlp.up_proj";
        case LayerWeight::down_proj: return "mlp.down_proj";
    }
    return "?";
}

uint64_t WeightView::numel() const {
    uint64_t n = 1;
    for (int64_t d : shape) n *= static_cast<uint64_t>(d);
    return n;
}

void WeightView::row_to_f32(int64_t r, float* out) const {
    convert_to_f32(dtype, data + static_cast<size_t>(r) * dtype_bytes(dtype, cols()), out, cols());
}

void WeightView::column_to_f32(int64_t c, float* out) const {
    if (dtype_block(dtype) > 1) {  // each element inside its row's block: dequantise that block
        const int64_t block = dtype_block(dtype), b0 = c / block * block;
        const uint64_t stride = dtype_bytes(dtype, cols());
        std::vector<float> run(block);
        for (int64_t r = 0; r < rows(); ++r) {
            convert_to_f32(dtype, data + r * stride + dtype_bytes(dtype, b0), run.data(), block);
            out[r] = run[c - b0];
        }
        return;
    }
    const size_t esize = dtype_size(dtype), stride = cols() * esize;
    const uint8_t* p = data + static_cast<size_t>(c) * esize;
    for (int64_t r = 0; r < rows(); ++r, p += stride) convert_to_f32(dtype, p, out + r, 1);
}

void WeightView::release() const { release_pages(data, dtype_bytes(dtype, numel())); }

struct Checkpoint::Impl {
    std::string dir;
    LlamaConfig config;
    Tokenizer tokenizer;
    std::string prefix;
    bool sharded = false;
    std::vector<std::unique_ptr<SafetensorsFile>> files;
    std::unique_ptr<GgufFile> gguf;  // a .gguf checkpoint: its tensors stand in for the safetensors
    std::string source_fingerprint;  // interp.source_fingerprint: the checkpoint interp convert read
    std::vector<ShardInfo> shards;
    std::unordered_map<std::string, Located> tensors;
    WeightView embed, lm_head, norm;
    bool tied = false;
    std::vector<std::array<WeightView, 9>> layers;
    std::vector<std::array<WeightView, 9>> biases;  // data nullptr where the model has none
    std::string fingerprint;
    std::string forward_refusal;

    void open_files();
    WeightView view(const std::string& hf_name, const std::vector<int64_t>& shape, const std::string& hint);
    void compute_fingerprint();
    void check_unread_tensors();
    void check_unread_gguf_tensors();

    std::vector<const WeightView*> all_views() const {
        std::vector<const WeightView*> v = {&embed, &norm};
        for (const auto& layer : layers)
            for (const auto& w : layer) v.push_back(&w);
        for (const auto& layer : biases)
            for (const auto& b : layer)
                if (b.data) v.push_back(&b);
        if (!tied) v.push_back(&lm_head);
        return v;
    }
};

void Checkpoint::Impl::open_files() {
    const std::string index_path = (fs::path(dir) / "model.safetensors.index.json").string();
    const std::string single_path = (fs::path(dir) / "model.safetensors").string();
    std::vector<std::string> names;  // shard file names, in order
    std::map<std::string, std::string> index_map;  // tensor -> shard file, from the index
    if (fs::exists(index_path)) {
        sharded = true;
        nlohmann::json index = json_read_file(index_path);
        if (!index.is_object() || !index.contains("weight_map") || !index["weight_map"].is_object())
            fail(index_path, ": no 'weight_map' object");
        for (const auto& [tensor, file] : index["weight_map"].items()) {
            if (!file.is_string()) fail(index_path, ": weight_map entry '", tensor, "' is not a file name");
            const std::string name = file.get<std::string>();
            if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
                fail(index_path, ": weight_map entry '", tensor, "' names '", name, "', not a file beside the index");
            std::error_code error;  // a name the file system refuses (too long, say) is an answer too
            if (!fs::exists(fs::path(dir) / name, error))
                fail(index_path, ": shard '", name, "' (holding tensor '", tensor, "') ",
                     error ? "cannot be opened: " + error.message() : std::string("does not exist"));
            index_map[tensor] = name;
            if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
        }
        if (names.empty()) fail(index_path, ": weight_map is empty");
        std::sort(names.begin(), names.end());
    } else if (fs::exists(single_path)) {
        names.push_back("model.safetensors");
    } else if (fs::exists(fs::path(dir) / "pytorch_model.bin") || fs::exists(fs::path(dir) / "pytorch_model.bin.index.json")) {
        fail(dir, ": no model.safetensors or model.safetensors.index.json (only pytorch_model.bin, which interp does "
                  "not read: convert it to safetensors first)");
    } else {
        fail(dir, ": no model.safetensors or model.safetensors.index.json");
    }

    for (const auto& name : names) {
        files.push_back(std::make_unique<SafetensorsFile>((fs::path(dir) / name).string()));
        const SafetensorsFile& f = *files.back();
        shards.push_back({f.path(), f.file_size(), static_cast<int>(f.tensors().size())});
        for (const auto& t : f.tensors()) {
            auto [it, inserted] = tensors.emplace(t.name, Located{&f, &t});
            if (!inserted) fail(f.path(), ": tensor '", t.name, "' is also in ", it->second.file->path());
        }
    }
    for (const auto& [tensor, name] : index_map) {
        auto it = tensors.find(tensor);
        if (it == tensors.end() || fs::path(it->second.file->path()).filename() != name)
            fail((fs::path(dir) / name).string(), ": tensor '", tensor,
                 "' listed in model.safetensors.index.json is not in this shard");
    }
}

WeightView Checkpoint::Impl::view(const std::string& hf_name, const std::vector<int64_t>& shape,
                                  const std::string& hint) {
    if (gguf) {  // the GGUF tensor of that name, its dimensions reversed into the Hugging Face shape
        const std::string name = gguf_tensor_name(hf_name);
        const GgufTensor* t = gguf->tensor(name);
        if (!t) fail(dir, ": missing tensor '", name, "'", hint);
        const auto d = ggml_dtype(t->type);
        if (!d) fail(dir, ": tensor '", name, "': type ", ggml_type_name(t->type), " is not read by interp (F32, F16, BF16, Q8_0, Q4_K, Q6_K are)");
        const std::vector<int64_t> hf_shape(t->ne.rbegin(), t->ne.rend());
        if (hf_shape != shape)
            fail(dir, ": tensor '", name, "': ne [", shape_string(t->ne).substr(1), ", but the llama.* keys imply [",
                 shape_string(std::vector<int64_t>(shape.rbegin(), shape.rend())).substr(1));
        return WeightView{hf_name, dir, *d, hf_shape, t->data};
    }
    const std::string name = prefix + hf_name;
    auto it = tensors.find(name);
    if (it == tensors.end()) fail(dir, ": missing tensor '", name, "'", hint);
    const auto& [file, info] = it->second;
    if (!dtype_is_float_weight(info->dtype))
        fail(file->path(), ": tensor '", name, "': dtype ", dtype_name(info->dtype), ", expected F32, F16 or BF16");
    if (info->shape != shape)
        fail(file->path(), ": tensor '", name, "': shape ", shape_string(info->shape), ", but ",
             config.nested ? "config.json (text_config)" : "config.json", " implies ", shape_string(shape));
    return WeightView{name, file->path(), info->dtype, info->shape, file->data(*info)};
}

// A tensor of the LLaMA part that nothing reads would be left out of the forward pass (transformers
// drops it with a warning): a bias whose config flag is off, a q_norm, quantization scales. The
// rotary inv_freq buffers older checkpoints carry are recomputed from the config, as transformers does.
void Checkpoint::Impl::check_unread_tensors() {
    std::set<std::string> read;
    for (const WeightView* w : all_views()) read.insert(w->name);
    read.insert(lm_head.name);
    std::vector<std::string> names;
    for (const auto& [name, located] : tensors) names.push_back(name);
    std::sort(names.begin(), names.end());
    const std::string config_name = config.nested ? "config.json (text_config)" : "config.json";
    for (const std::string& name : names) {
        if (name.rfind(prefix, 0) != 0 || read.count(name)) continue;
        const std::string rest = name.substr(prefix.size());
        if (rest.rfind("model.", 0) != 0 && rest.rfind("lm_head.", 0) != 0) continue;
        if (rest.size() >= 19 && rest.compare(rest.size() - 19, 19, "rotary_emb.inv_freq") == 0) continue;
        const std::string file = tensors.at(name).file->path();
        const bool attention = rest.find(".self_attn.") != std::string::npos;
        const bool mlp = rest.find(".mlp.") != std::string::npos;
        if ((attention || mlp) && rest.size() > 5 && rest.compare(rest.size() - 5, 5, ".bias") == 0) {
            const char* flag = attention ? "attention_bias" : "mlp_bias";
            forward_refusal = cat(file, ": tensor '", name, "' is a bias, but ", config_name, " has ", flag,
                                  " false: the forward pass would leave it out");
        } else {
            forward_refusal = cat(file, ": tensor '", name, "' is not one interp's forward pass reads (it would be "
                                                            "left out)");
        }
        return;
    }
    // transformers ties lm_head to embed_tokens when the config says so, whatever lm_head.weight holds.
    if (config.tie_embeddings && !tied &&
        (lm_head.dtype != embed.dtype || std::memcmp(lm_head.data, embed.data, dtype_bytes(lm_head.dtype, lm_head.numel())) != 0))
        forward_refusal = cat(lm_head.file, ": tensor '", lm_head.name, "' differs from embed_tokens, but ", config_name,
                              " has tie_word_embeddings true (transformers would use embed_tokens)");
}

// A GGUF tensor of the LLaMA part that nothing reads would be left out of the forward pass.
void Checkpoint::Impl::check_unread_gguf_tensors() {
    std::set<std::string> read;
    for (const WeightView* w : all_views()) read.insert(gguf_tensor_name(w->name));
    for (const GgufTensor& t : gguf->tensors())
        if (!read.count(t.name) && (t.name.rfind("blk.", 0) == 0 || t.name.rfind("output", 0) == 0 || t.name.rfind("token_embd", 0) == 0)) {
            forward_refusal = cat(dir, ": tensor '", t.name, "' is not one interp's forward pass reads (it would be left out)");
            return;
        }
}

void Checkpoint::Impl::compute_fingerprint() {
    Hasher h;
    h.update("interp.model/1\n" + config_canonical(config) + "\n");
    for (const WeightView* w : all_views()) {
        h.update(cat(w->name.substr(prefix.size()), " ", dtype_name(w->dtype), " ", shape_string(w->shape), "\n"));
        const uint64_t bytes = dtype_bytes(w->dtype, w->numel()), chunk = 4096;
        if (bytes <= 3 * chunk) {
            h.update(w->data, bytes);
        } else {
            h.update(w->data, chunk);
            h.update(w->data + (bytes / 2 - chunk / 2), chunk);
            h.update(w->data + (bytes - chunk), chunk);
        }
    }
    fingerprint = "xxh3:" + hex64(h.digest());
}

Checkpoint::Checkpoint(const std::string& dir) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.dir = dir;
    const bool gguf = fs::is_regular_file(dir) && fs::path(dir).extension() == ".gguf";
    if (gguf) {
        m.gguf = std::make_unique<GgufFile>(dir);
        m.config = gguf_llama_config(*m.gguf);
        if (const GgufValue* s = m.gguf->find("interp.source_fingerprint"); s && s->type == GgufValueType::string)
            m.source_fingerprint = s->s;
    } else {
        if (!fs::is_directory(dir)) fail(dir, ": not a directory (expected a checkpoint folder with config.json, or a .gguf file)");
        const std::string config_path = (fs::path(dir) / "config.json").string();
        if (!fs::exists(config_path)) fail(dir, ": no config.json (is this a Hugging Face checkpoint folder?)");
        m.config = config_load(config_path);
        m.open_files();
    }

    const LlamaConfig& c = m.config;
    if (m.tensors.count("language_model.model.embed_tokens.weight"))
        m.prefix = "language_model.";
    else if (!gguf && !m.tensors.count("model.embed_tokens.weight"))
        fail(dir, ": missing tensor 'model.embed_tokens.weight' (or 'language_model.model.embed_tokens.weight')");

    m.embed = m.view("model.embed_tokens.weight", {c.vocab_size, c.d_model}, "");
    m.norm = m.view("model.norm.weight", {c.d_model}, "");
    const std::string layers_hint = cat(" (config.json says num_hidden_layers = ", c.n_layers, ")");
    for (int64_t l = 0; l < c.n_layers; ++l) {
        std::array<WeightView, 9> layer;
        for (size_t i = 0; i < kLayerWeights.size(); ++i)
            layer[i] = m.view(cat("model.layers.", l, ".", layer_weight_name(kLayerWeights[i]), ".weight"),
                              expected_shape(c, kLayerWeights[i]), layers_hint);
        m.layers.push_back(std::move(layer));
        std::array<WeightView, 9> biases;
        for (size_t i = 0; i < kLayerWeights.size(); ++i)
            if (has_bias(c, kLayerWeights[i]))
                biases[i] = m.view(cat("model.layers.", l, ".", layer_weight_name(kLayerWeights[i]), ".bias"),
                                   {expected_shape(c, kLayerWeights[i])[0]},
                                   kLayerWeights[i] >= LayerWeight::gate_proj ? " (config.json sets mlp_bias)"
                                                                              : " (config.json sets attention_bias)");
        m.biases.push_back(std::move(biases));
    }
    if (gguf ? m.gguf->tensor("output.weight") != nullptr : m.tensors.count(m.prefix + "lm_head.weight") > 0) {
        m.lm_head = m.view("lm_head.weight", {c.vocab_size, c.d_model}, "");
    } else if (c.tie_embeddings) {
        m.tied = true;
        m.lm_head = m.embed;
    } else {
        fail(dir, ": missing tensor '", m.prefix, "lm_head.weight' (config.json does not set tie_word_embeddings)");
    }

    const std::string tokenizer_path = (fs::path(dir) / "tokenizer.model").string();
    if (gguf) {
        m.tokenizer = gguf_tokenizer(*m.gguf, c.vocab_size);
        if (!m.tokenizer.available()) warn(cat(dir, ": no tokenizer.ggml.tokens; token ids print as <id>"));
    } else if (fs::exists(tokenizer_path)) {
        m.tokenizer = Tokenizer::load(tokenizer_path);
        if (m.tokenizer.size() > c.vocab_size)
            fail(tokenizer_path, ": ", m.tokenizer.size(), " pieces, but embed_tokens has only ", c.vocab_size, " rows");
    } else {
        warn(cat(dir, ": no tokenizer.model; token ids print as <id>"));
    }
    m.forward_refusal = c.forward_refusal;
    if (m.forward_refusal.empty()) gguf ? m.check_unread_gguf_tensors() : m.check_unread_tensors();
    m.compute_fingerprint();
}

Checkpoint::~Checkpoint() = default;
Checkpoint::Checkpoint(Checkpoint&&) noexcept = default;
Checkpoint& Checkpoint::operator=(Checkpoint&&) noexcept = default;

const std::string& Checkpoint::dir() const { return impl_->dir; }
const LlamaConfig& Checkpoint::config() const { return impl_->config; }
const Tokenizer& Checkpoint::tokenizer() const { return impl_->tokenizer; }
const std::string& Checkpoint::prefix() const { return impl_->prefix; }
const std::vector<ShardInfo>& Checkpoint::shards() const { return impl_->shards; }
bool Checkpoint::sharded() const { return impl_->sharded; }
bool Checkpoint::gguf() const { return impl_->gguf != nullptr; }
const std::string& Checkpoint::source_fingerprint() const { return impl_->source_fingerprint; }
const WeightView& Checkpoint::embed_tokens() const { return impl_->embed; }
const WeightView& Checkpoint::lm_head() const { return impl_->lm_head; }
bool Checkpoint::lm_head_tied() const { return impl_->tied; }
const WeightView& Checkpoint::final_norm() const { return impl_->norm; }
const std::string& Checkpoint::fingerprint() const { return impl_->fingerprint; }

const WeightView& Checkpoint::layer(int64_t l, LayerWeight w) const {
    return impl_->layers.at(static_cast<size_t>(l))[static_cast<size_t>(w)];
}

const WeightView* Checkpoint::layer_bias(int64_t l, LayerWeight w) const {
    const WeightView& b = impl_->biases.at(static_cast<size_t>(l))[static_cast<size_t>(w)];
    return b.data ? &b : nullptr;
}

const std::string& Checkpoint::forward_refusal() const { return impl_->forward_refusal; }

DType Checkpoint::dtype() const { return impl_->embed.dtype; }

bool Checkpoint::mixed_dtypes() const {
    for (const WeightView* w : impl_->all_views())
        if (w->dtype != impl_->embed.dtype) return true;
    return false;
}

uint64_t Checkpoint::parameter_count() const {
    uint64_t n = 0;
    for (const WeightView* w : impl_->all_views()) n += w->numel();
    return n;
}

uint64_t Checkpoint::weight_bytes() const {
    uint64_t n = 0;
    for (const WeightView* w : impl_->all_views()) n += dtype_bytes(w->dtype, w->numel());
    return n;
}

std::vector<const WeightView*> Checkpoint::weights() const { return impl_->all_views(); }

int64_t Checkpoint::required_tensors() const { return static_cast<int64_t>(impl_->all_views().size()); }

int64_t Checkpoint::other_tensors() const { return static_cast<int64_t>(other_tensor_names().size()); }

std::vector<std::string> Checkpoint::other_tensor_names() const {
    std::set<std::string> read;
    for (const WeightView* w : impl_->all_views()) read.insert(w->name);
    read.insert(impl_->lm_head.name);
    std::vector<std::string> names;
    for (const auto& [name, located] : impl_->tensors)
        if (!read.count(name)) names.push_back(name);
    std::sort(names.begin(), names.end());
    return names;
}

std::optional<WeightView> Checkpoint::other_tensor(const std::string& name) const {
    auto it = impl_->tensors.find(name);
    if (it == impl_->tensors.end() || name == impl_->lm_head.name) return std::nullopt;
    for (const WeightView* w : impl_->all_views())
        if (w->name == name) return std::nullopt;  // the LLaMA part's: read through its accessors
    const auto& [file, info] = it->second;
    return WeightView{name, file->path(), info->dtype, info->shape, file->data(*info)};
}

}  // namespace interp::model
