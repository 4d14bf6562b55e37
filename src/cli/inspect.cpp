// interp inspect MODEL_DIR [--json]: what a checkpoint holds, and whether the pipeline can use it.
// Opening the checkpoint performs the check; a problem is reported as one line and exit status 1,
// as is a model the forward pass would refuse (a config field or tensor it does not compute).
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>

#include "src/cli/commands.h"
#include "src/core/error.h"
#include "src/model/actions.h"
#include "src/model/checkpoint.h"
#include "src/vision/openvla-vision.h"

namespace interp::cli {

namespace {

std::string human_count(uint64_t n) {
    char buf[32];
    if (n >= 1'000'000'000)
        std::snprintf(buf, sizeof buf, "%.2f B", n / 1e9);
    else if (n >= 1'000'000)
        std::snprintf(buf, sizeof buf, "%.2f M", n / 1e6);
    else if (n >= 1'000)
        std::snprintf(buf, sizeof buf, "%.1f K", n / 1e3);
    else
        std::snprintf(buf, sizeof buf, "%llu", static_cast<unsigned long long>(n));
    return buf;
}

std::string human_bytes(uint64_t n) {
    char buf[32];
    if (n >= (1ull << 30))
        std::snprintf(buf, sizeof buf, "%.2f GiB", n / double(1ull << 30));
    else
        std::snprintf(buf, sizeof buf, "%.1f MiB", n / double(1ull << 20));
    return buf;
}

// "llama3 ×8 (low 1, high 4, original 8192)", "linear ×4", "none".
std::string rope_scaling_text(const model::LlamaConfig& c) {
    const model::RopeScaling& r = c.rope_scaling;
    std::string s = model::rope_scaling_name(r.type);
    if (r.type != model::RopeScalingType::none) s += cat(" ×", r.factor);
    if (r.type == model::RopeScalingType::dynamic) s += cat(" (NTK past max_position_embeddings ", c.max_positions, ")");
    if (r.type == model::RopeScalingType::llama3)
        s += cat(" (low ", r.low_freq_factor, ", high ", r.high_freq_factor, ", original ", r.original_max_positions, ")");
    return s;
}

std::vector<std::string> bias_names(const model::LlamaConfig& c) {
    std::vector<std::string> names;
    if (c.attention_bias) names.push_back("attention");
    if (c.mlp_bias) names.push_back("mlp");
    return names;
}

nlohmann::ordered_json rope_scaling_json(const model::LlamaConfig& c) {
    const model::RopeScaling& r = c.rope_scaling;
    if (r.type == model::RopeScalingType::none) return nullptr;
    nlohmann::ordered_json j = {{"type", model::rope_scaling_name(r.type)}, {"factor", r.factor}};
    if (r.type == model::RopeScalingType::llama3) {
        j["low_freq_factor"] = r.low_freq_factor;
        j["high_freq_factor"] = r.high_freq_factor;
        j["original_max_position_embeddings"] = r.original_max_positions;
    }
    return j;
}

// "DINOv2-like" towers are told apart by what they hold, not by name.
std::string tower_text(const vision::VitTower& t) {
    const vision::VitShape& s = t.shape();
    std::string prefix_tokens = s.class_token ? "class token" : "no class token";
    if (s.registers > 0) prefix_tokens += cat(" + ", s.registers, " registers");
    return cat(t.prefix(), ": width ", s.width, ", ", s.depth, " blocks (reads block ", s.read_block, "), ", s.heads, " heads, MLP ",
               s.mlp, ", patch ", s.patch, ", ", prefix_tokens, s.layer_scale ? ", LayerScale" : "");
}

nlohmann::ordered_json tower_json(const vision::VitTower& t) {
    const vision::VitShape& s = t.shape();
    return {{"prefix", t.prefix()}, {"width", s.width}, {"depth", s.depth}, {"read_block", s.read_block}, {"heads", s.heads},
            {"mlp", s.mlp}, {"patch", s.patch}, {"class_token", s.class_token}, {"registers", s.registers},
            {"layer_scale", s.layer_scale}, {"gflop", s.flops() / 1e9}};
}

std::vector<std::string> norm_stats_keys(const model::Checkpoint& ck) {
    std::vector<std::string> keys;
    const auto& raw = ck.config().raw;
    if (raw.contains("norm_stats") && raw["norm_stats"].is_object())
        for (const auto& [k, v] : raw["norm_stats"].items()) keys.push_back(k);
    return keys;
}

nlohmann::ordered_json vision_json(const model::Checkpoint& ck, const vision::OpenVlaVision& v) {
    const model::ActionTokenizer actions = model::ActionTokenizer::for_checkpoint(ck);
    const int64_t fused = v.featurizer().shape().width + v.fused_featurizer().shape().width;
    return {{"image", v.image()},
            {"patches", v.patches()},
            {"towers", {tower_json(v.featurizer()), tower_json(v.fused_featurizer())}},
            {"projector", {fused, v.projector_hidden(), v.width(), v.width()}},
            {"projector_gflop", v.projector_flops() / 1e9},
            {"unused_tensors", v.unused()},
            {"action_bins", actions.bins()},
            {"action_tokens", {actions.first_token(), actions.first_token() + actions.bins() - 1}},
            {"norm_stats", norm_stats_keys(ck)}};
}

void print_vision(const model::Checkpoint& ck, const vision::OpenVlaVision& v) {
    auto row = [](const char* key, const std::string& value) { std::printf("%-13s %s\n", key, value.c_str()); };
    row("image", cat(v.image(), " x ", v.image(), " pixels, ", v.patches(), " patches"));
    row("vision", tower_text(v.featurizer()));
    row("", tower_text(v.fused_featurizer()));
    const int64_t fused = v.featurizer().shape().width + v.fused_featurizer().shape().width;
    row("projector", cat(fused, " -> ", v.projector_hidden(), " -> ", v.width(), " -> ", v.width(), " (GELU between)"));
    const std::vector<std::string> unused = v.unused();
    row("unused", unused.empty() ? std::string("none") : cat(unused.size(), " tensors the image path does not read (final norms, pooling head, last blocks), first ", unused.front()));
    const model::ActionTokenizer actions = model::ActionTokenizer::for_checkpoint(ck);
    row("actions", cat(actions.bins(), " bins, tokens ", actions.first_token(), "-", actions.first_token() + actions.bins() - 1));
    std::string keys;
    for (const auto& k : norm_stats_keys(ck)) keys += (keys.empty() ? "" : ", ") + k;
    row("norm_stats", keys.empty() ? std::string("none") : keys);
}

nlohmann::ordered_json inspect_json(const model::Checkpoint& ck) {
    const model::LlamaConfig& c = ck.config();
    nlohmann::ordered_json shards = nlohmann::ordered_json::array();
    for (const auto& s : ck.shards())
        shards.push_back({{"file", std::filesystem::path(s.path).filename().string()}, {"bytes", s.bytes},
                          {"tensors", s.tensors}});
    nlohmann::ordered_json j = {
        {"model", ck.dir()},
        {"architecture", c.architecture},
        {"llama_config", c.nested ? "text_config" : "top level"},
        {"tensor_prefix", ck.prefix()},
        {"layers", c.n_layers},
        {"d_model", c.d_model},
        {"d_ff", c.d_ff},
        {"heads", c.n_heads},
        {"kv_heads", c.n_kv_heads},
        {"head_dim", c.head_dim},
        {"vocab_rows", c.vocab_size},
        {"tokenizer_pieces", ck.tokenizer().size()},
        {"dtype", ck.mixed_dtypes() ? std::string("mixed") : std::string(dtype_name(ck.dtype()))},
        {"parameters", ck.parameter_count()},
        {"weight_bytes", ck.weight_bytes()},
        {"other_tensors", ck.other_tensors()},
        {"lm_head_tied", ck.lm_head_tied()},
        {"rms_norm_eps", c.rms_norm_eps},
        {"rope_theta", c.rope_theta},
        {"max_position_embeddings", c.max_positions},
        {"rope_scaling", rope_scaling_json(c)},
        {"biases", bias_names(c)},
        {"activation", model::activation_name(c.activation)},
        {"defaulted_fields", c.defaulted},
        {"shards", shards},
        {"fingerprint", ck.fingerprint()},
        {"synthetic", c.raw.contains("interp_synthetic")},
        {"check", {{"ok", true}, {"tensors_checked", ck.required_tensors()}}},
    };
    return j;
}

void print_text(const model::Checkpoint& ck) {
    const model::LlamaConfig& c = ck.config();
    auto row = [](const char* key, const std::string& value) { std::printf("%-13s %s\n", key, value.c_str()); };
    std::string model = ck.dir();
    if (c.raw.contains("interp_synthetic")) model += "  (synthetic: seeded random weights with planted neurons)";
    row("model", model);
    if (ck.gguf()) {
        row("format", "GGUF (llama.cpp): llama.* keys, tensor names blk.N.*, q and k rows in llama.cpp's order");
        if (!ck.source_fingerprint().empty()) row("converted", "by interp convert from the checkpoint " + ck.source_fingerprint());
    } else {
        row("architecture",
            c.architecture + (c.nested ? ", LLaMA backbone config under text_config" : ", LLaMA config at top level"));
        row("tensor names", ck.prefix().empty() ? "no prefix" : "prefix '" + ck.prefix() + "'");
    }
    row("layers", std::to_string(c.n_layers));
    row("d_model", std::to_string(c.d_model));
    row("d_ff", cat(c.d_ff, "  (", human_count(uint64_t(c.d_ff) * c.n_layers), " FFN neurons in all)"));
    row("heads", cat(c.n_heads, "  (", c.n_kv_heads, " key/value heads, head_dim ", c.head_dim, ")"));
    const int64_t pieces = ck.tokenizer().size();
    std::string vocab = cat(c.vocab_size, " rows");
    if (ck.tokenizer().available() && pieces < c.vocab_size)
        vocab += cat("  (", pieces, " tokenizer pieces + ", c.vocab_size - pieces, " padding rows)");
    row("vocab", vocab);
    std::map<std::string, int> types;
    for (const model::WeightView* w : ck.weights()) ++types[std::string(dtype_name(w->dtype))];
    std::string mix;
    for (const auto& [t, n] : types) mix += cat(mix.empty() ? "" : ", ", t, " × ", n);
    row("dtype", ck.mixed_dtypes() ? "mixed (" + mix + ")" : std::string(dtype_name(ck.dtype())));
    std::string params = human_count(ck.parameter_count()) + " in the LLaMA part (" + human_bytes(ck.weight_bytes()) + ")";
    if (ck.other_tensors() > 0) params += cat(", plus ", ck.other_tensors(), " other tensors (vision, projector)");
    row("parameters", params);
    row("lm_head", ck.lm_head_tied() ? "tied to embed_tokens" : "separate (untied)");
    row("norm, rope", cat("rms_norm_eps ", c.rms_norm_eps, ", rope_theta ", c.rope_theta));
    row("rope scaling", rope_scaling_text(c));
    std::string biases;
    for (const auto& n : bias_names(c)) biases += (biases.empty() ? "" : ", ") + n;
    row("biases", biases.empty() ? "none" : biases);
    row("activation", model::activation_name(c.activation));
    row("tokenizer", ck.tokenizer().available() ? cat(ck.gguf() ? "tokenizer.ggml.*, " : "tokenizer.model, ", pieces, " pieces")
                                                : std::string("none (ids print as <id>)"));
    if (!c.defaulted.empty()) {
        std::string names;
        for (const auto& n : c.defaulted) names += (names.empty() ? "" : ", ") + n;
        row("defaults", "absent from config.json, transformers' defaults used: " + names);
    }
    if (!ck.gguf()) row("shards", cat(ck.shards().size(), ck.sharded() ? "  (through model.safetensors.index.json)" : ""));
    for (const auto& s : ck.shards())
        std::printf("  %-40s %12s  %4d tensors\n", std::filesystem::path(s.path).filename().c_str(),
                    human_bytes(s.bytes).c_str(), s.tensors);
    row("fingerprint", ck.fingerprint());
    row("check", cat("ok: all ", ck.required_tensors(),
                     " tensors the pipeline reads are present, of a type it reads, and shaped as ",
                     ck.gguf() ? "the llama.* keys imply" : "config.json implies"));
}

}  // namespace

void add_inspect_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("inspect", "Describe a checkpoint and check it has every tensor the pipeline needs");
    static std::string dir;
    static bool json = false;
    cmd->add_option("MODEL_DIR", dir, "Checkpoint folder (config.json, *.safetensors, tokenizer.model)")->required();
    cmd->add_flag("--json", json, "Print one JSON object instead of the table");
    cmd->callback([] {
        model::Checkpoint ck(dir);
        if (!ck.forward_refusal().empty()) fail(ck.forward_refusal());
        // An OpenVLA checkpoint's image path is checked too: every tower and projector tensor.
        const std::optional<vision::OpenVlaVision> v = vision::has_vision(ck) ? std::optional<vision::OpenVlaVision>(std::in_place, ck) : std::nullopt;
        if (json) {
            nlohmann::ordered_json j = inspect_json(ck);
            if (v) j["vision"] = vision_json(ck, *v);
            std::printf("%s\n", j.dump(2).c_str());
        } else {
            print_text(ck);
            if (v) print_vision(ck, *v);
        }
    });
}

}  // namespace interp::cli
