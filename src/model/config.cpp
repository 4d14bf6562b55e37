#include "model/config.h"

#include "core/error.h"
#include "core/json-file.h"

namespace interp {

LlamaConfig config_load(const std::string& path) { return config_parse(json_read_file(path), path); }

LlamaConfig config_parse(const nlohmann::json& json, const std::string& path) {
    if (!json.is_object()) fail(path, ": not a JSON object");
    LlamaConfig c;
    if (auto it = json.find("architectures"); it != json.end() && it->is_array() && !it->empty() &&
                                              (*it)[0].is_string())
        c.architecture = (*it)[0].get<std::string>();

    const nlohmann::json* text = &json;
    std::string where = path;
    if (auto it = json.find("text_config"); it != json.end()) {
        if (!it->is_object()) fail(path, ": 'text_config' is not a JSON object");
        text = &*it;
        c.nested = true;
        where = path + ": text_config";
    }
    if (auto it = text->find("model_type"); it != text->end()) {
        if (!it->is_string() || it->get<std::string>() != "llama")
            fail(where, ": model_type ", it->dump(), " is not a LLaMA model (interp reads model_type \"llama\")");
    } else if (!c.nested && c.architecture.find("Llama") == std::string::npos) {
        fail(path, ": no model_type and architecture '", c.architecture, "' is not LLaMA");
    }
    if (c.architecture.empty()) c.architecture = c.nested ? "unknown" : "LlamaForCausalLM";

    auto get_int = [&](const char* key, int64_t& out) {
        if (!text->contains(key)) {
            c.defaulted.push_back(key);
            return;
        }
        out = json_get_int(*text, key, where);
        if (out <= 0) fail(where, ": '", key, "' must be positive, not ", out);
    };
    auto get_number = [&](const char* key, double& out) {
        if (!text->contains(key)) {
            c.defaulted.push_back(key);
            return;
        }
        out = json_get_number(*text, key, where);
        if (!(out > 0)) fail(where, ": '", key, "' must be positive, not ", out);
    };
    get_int("num_hidden_layers", c.n_layers);
    get_int("hidden_size", c.d_model);
    get_int("intermediate_size", c.d_ff);
    get_int("num_attention_heads", c.n_heads);
    c.n_kv_heads = c.n_heads;
    if (text->contains("num_key_value_heads") && !(*text)["num_key_value_heads"].is_null())
        get_int("num_key_value_heads", c.n_kv_heads);
    else
        c.defaulted.push_back("num_key_value_heads");
    get_int("vocab_size", c.vocab_size);
    get_int("max_position_embeddings", c.max_positions);
    get_number("rms_norm_eps", c.rms_norm_eps);
    get_number("rope_theta", c.rope_theta);
    if (text->contains("tie_word_embeddings"))
        c.tie_embeddings = json_get_bool(*text, "tie_word_embeddings", where);
    else
        c.defaulted.push_back("tie_word_embeddings");
    if (auto it = text->find("torch_dtype"); it != text->end() && it->is_string())
        c.torch_dtype = it->get<std::string>();
    else if (auto top = json.find("torch_dtype"); top != json.end() && top->is_string())
        c.torch_dtype = top->get<std::string>();

    if (text->contains("head_dim") && !(*text)["head_dim"].is_null()) {
        get_int("head_dim", c.head_dim);
    } else {
        if (c.d_model % c.n_heads != 0)
            fail(where, ": hidden_size ", c.d_model, " is not a multiple of num_attention_heads ", c.n_heads);
        c.head_dim = c.d_model / c.n_heads;
    }
    if (c.n_heads % c.n_kv_heads != 0)
        fail(where, ": num_attention_heads ", c.n_heads, " is not a multiple of num_key_value_heads ", c.n_kv_heads);
    if (c.head_dim % 2 != 0) fail(where, ": head_dim ", c.head_dim, " must be even for rotary embeddings");
    c.raw = json;
    return c;
}

std::string config_canonical(const LlamaConfig& c) {
    return cat("llama layers=", c.n_layers, " d_model=", c.d_model, " d_ff=", c.d_ff, " heads=", c.n_heads,
               " kv_heads=", c.n_kv_heads, " head_dim=", c.head_dim, " vocab=", c.vocab_size,
               " eps=", c.rms_norm_eps, " rope_theta=", c.rope_theta, " tied=", c.tie_embeddings);
}

}  // namespace interp
