#include "src/model/config.h"

#include "src/core/error.h"
#include "src/core/json-file.h"

namespace interp::model {

namespace {

// The forward-pass fields. A value interp does not compute is not thrown: it becomes the config's
// forward_refusal (the first one found), so that readers of the projection weights still open it.
struct ForwardFields {
    const nlohmann::json& text;
    const std::string& where;
    LlamaConfig& c;

    void refuse(const std::string& line) {
        if (c.forward_refusal.empty()) c.forward_refusal = line;
    }

    void activation() {
        auto it = text.find("hidden_act");
        if (it == text.end()) {
            c.defaulted.push_back("hidden_act");
            return;
        }
        for (Activation a : {Activation::silu, Activation::gelu, Activation::gelu_tanh, Activation::relu})
            if (*it == activation_name(a)) {
                c.activation = a;
                return;
            }
        refuse(cat(where, ": hidden_act ", it->dump(),
                   " is not computed by interp's forward pass (silu, gelu, gelu_pytorch_tanh and relu are)"));
    }

    void bias_flag(const char* key, bool& out) {
        auto it = text.find(key);
        if (it == text.end() || it->is_null()) return;
        if (!it->is_boolean()) return refuse(cat(where, ": ", key, " ", it->dump(), " is not true or false"));
        out = it->get<bool>();
    }

    // rope_scaling, or rope_parameters (transformers 5 writes rope_type and rope_theta there).
    void rope() {
        const bool has_scaling = text.contains("rope_scaling") && !text["rope_scaling"].is_null();
        const bool has_parameters = text.contains("rope_parameters") && !text["rope_parameters"].is_null();
        if (has_scaling && has_parameters)
            return refuse(cat(where, ": both rope_scaling and rope_parameters are set; interp does not guess which "
                                     "one the model was trained with"));
        if (!has_scaling && !has_parameters) return;
        const char* field = has_scaling ? "rope_scaling" : "rope_parameters";
        const nlohmann::json& r = text[field];
        if (!r.is_object()) return refuse(cat(where, ": ", field, " ", r.dump(), " is not a JSON object"));
        try {
            rope_fields(r, cat(where, ": ", field));
        } catch (const Error& e) {
            refuse(e.what());
        }
    }

    void rope_fields(const nlohmann::json& r, const std::string& at) {
        // transformers copies a legacy "type" over "rope_type"; two different ones are ambiguous.
        std::string type;
        for (const char* key : {"rope_type", "type"}) {
            if (!r.contains(key)) continue;
            const std::string value = json_get_string(r, key, at);
            if (!type.empty() && value != type)
                fail(at, ": 'type' \"", value, "\" and 'rope_type' \"", type, "\" disagree");
            type = value;
        }
        if (type.empty()) fail(at, ": no 'rope_type' (or 'type')");
        if (r.contains("rope_theta")) {
            c.rope_theta = json_get_number(r, "rope_theta", at);
            if (!(c.rope_theta > 0)) fail(at, ": 'rope_theta' must be positive, not ", c.rope_theta);
            std::erase(c.defaulted, std::string("rope_theta"));
        }
        RopeScaling& s = c.rope_scaling;
        if (type == "default") return;
        if (type != "linear" && type != "dynamic" && type != "llama3")
            fail(at, ": rope_type \"", type, "\" is not computed by interp's forward pass (default, linear, dynamic and "
                     "llama3 are)");
        s.type = type == "linear" ? RopeScalingType::linear : type == "dynamic" ? RopeScalingType::dynamic
                                                                                : RopeScalingType::llama3;
        auto positive = [&](const char* key) {
            const double v = json_get_number(r, key, at);
            if (!(v > 0)) fail(at, ": '", key, "' must be positive, not ", v);
            return v;
        };
        s.factor = positive("factor");
        if (s.type == RopeScalingType::dynamic && c.head_dim <= 2)
            fail(at, ": dynamic scaling needs head_dim above 2, not ", c.head_dim);
        if (s.type != RopeScalingType::llama3) return;
        s.low_freq_factor = positive("low_freq_factor");
        s.high_freq_factor = positive("high_freq_factor");
        if (s.high_freq_factor <= s.low_freq_factor)
            fail(at, ": 'high_freq_factor' ", s.high_freq_factor, " must exceed 'low_freq_factor' ", s.low_freq_factor);
        s.original_max_positions = json_get_int(r, "original_max_position_embeddings", at);
        if (s.original_max_positions <= 0)
            fail(at, ": 'original_max_position_embeddings' must be positive, not ", s.original_max_positions);
    }

    // Fields LlamaForCausalLM would not compute as written: quantized weights, partial rotary.
    void unsupported() {
        if (auto it = text.find("quantization_config"); it != text.end() && !it->is_null()) {
            const auto method = it->is_object() ? it->find("quant_method") : it->end();
            refuse(cat(where, ": quantization_config quant_method ",
                       method != it->end() ? method->dump() : std::string("(none given)"),
                       ": interp's forward pass reads unquantized F32, F16 and BF16 weights only"));
        }
        if (auto it = text.find("partial_rotary_factor"); it != text.end() && *it != 1.0)
            refuse(cat(where, ": partial_rotary_factor ", it->dump(),
                       " is not computed by interp's forward pass (LLaMA rotates the whole head)"));
    }
};

// The forward-pass fields that differ from plain LLaMA (nothing for a plain model, whose
// fingerprint therefore stays what it was before these fields were read).
std::string forward_canonical(const LlamaConfig& c) {
    std::string s;
    const RopeScaling& r = c.rope_scaling;
    if (r.type != RopeScalingType::none) s += cat(" rope_scaling=", rope_scaling_name(r.type), ":", r.factor);
    if (r.type == RopeScalingType::llama3)
        s += cat(":", r.low_freq_factor, ":", r.high_freq_factor, ":", r.original_max_positions);
    if (!c.rope_freq_factors.empty()) {
        s += " rope_freqs=";
        for (const double f : c.rope_freq_factors) s += cat(f, ",");
    }
    if (c.activation != Activation::silu) s += cat(" act=", activation_name(c.activation));
    if (c.attention_bias) s += " attention_bias";
    if (c.mlp_bias) s += " mlp_bias";
    return s;
}

}  // namespace

const char* activation_name(Activation a) {
    switch (a) {
        case Activation::silu: return "silu";
        case Activation::gelu: return "gelu";
        case Activation::gelu_tanh: return "gelu_pytorch_tanh";
        case Activation::relu: return "relu";
    }
    return "?";
}

const char* rope_scaling_name(RopeScalingType t) {
    switch (t) {
        case RopeScalingType::none: return "none";
        case RopeScalingType::linear: return "linear";
        case RopeScalingType::dynamic: return "dynamic";
        case RopeScalingType::llama3: return "llama3";
    }
    return "?";
}

LlamaConfig config_load(const std::string& path) { return config_parse(json_read_file(path), path); }

namespace {

// The shape fields of a config's text section; a missing one keeps its default and is listed.
struct ShapeFields {
    const nlohmann::json& text;
    const std::string& where;
    LlamaConfig& c;

    void positive_int(const char* key, int64_t& out) {
        if (!text.contains(key)) {
            c.defaulted.push_back(key);
            return;
        }
        out = json_get_int(text, key, where);
        if (out <= 0) fail(where, ": '", key, "' must be positive, not ", out);
    }

    void positive_number(const char* key, double& out) {
        if (!text.contains(key)) {
            c.defaulted.push_back(key);
            return;
        }
        out = json_get_number(text, key, where);
        if (!(out > 0)) fail(where, ": '", key, "' must be positive, not ", out);
    }

    bool present(const char* key) const { return text.contains(key) && !text[key].is_null(); }

    void sizes() {
        positive_int("num_hidden_layers", c.n_layers);
        positive_int("hidden_size", c.d_model);
        positive_int("intermediate_size", c.d_ff);
        positive_int("num_attention_heads", c.n_heads);
        c.n_kv_heads = c.n_heads;
        if (present("num_key_value_heads")) positive_int("num_key_value_heads", c.n_kv_heads);
        else c.defaulted.push_back("num_key_value_heads");
        positive_int("vocab_size", c.vocab_size);
        positive_int("max_position_embeddings", c.max_positions);
        positive_number("rms_norm_eps", c.rms_norm_eps);
        positive_number("rope_theta", c.rope_theta);
        if (text.contains("tie_word_embeddings")) c.tie_embeddings = json_get_bool(text, "tie_word_embeddings", where);
        else c.defaulted.push_back("tie_word_embeddings");
    }

    // head_dim is given or follows from hidden_size; the heads must divide evenly.
    void heads() {
        if (present("head_dim")) {
            positive_int("head_dim", c.head_dim);
        } else {
            if (c.d_model % c.n_heads != 0)
                fail(where, ": hidden_size ", c.d_model, " is not a multiple of num_attention_heads ", c.n_heads);
            c.head_dim = c.d_model / c.n_heads;
        }
        if (c.n_heads % c.n_kv_heads != 0)
            fail(where, ": num_attention_heads ", c.n_heads, " is not a multiple of num_key_value_heads ", c.n_kv_heads);
        if (c.head_dim % 2 != 0) fail(where, ": head_dim ", c.head_dim, " must be even for rotary embeddings");
    }
};

std::string first_architecture(const nlohmann::json& json) {
    if (auto it = json.find("architectures"); it != json.end() && it->is_array() && !it->empty() && (*it)[0].is_string())
        return (*it)[0].get<std::string>();
    return "";
}

// The text model's section: text_config when the config nests one (a VLM), else the whole file.
const nlohmann::json& text_section(const nlohmann::json& json, const std::string& path, LlamaConfig& c,
                                   std::string& where) {
    where = path;
    auto it = json.find("text_config");
    if (it == json.end()) return json;
    if (!it->is_object()) fail(path, ": 'text_config' is not a JSON object");
    c.nested = true;
    where = path + ": text_config";
    return *it;
}

void require_llama(const nlohmann::json& text, const std::string& path, const std::string& where, LlamaConfig& c) {
    if (auto it = text.find("model_type"); it != text.end()) {
        if (!it->is_string() || it->get<std::string>() != "llama")
            fail(where, ": model_type ", it->dump(), " is not a LLaMA model (interp reads model_type \"llama\")");
    } else if (!c.nested && c.architecture.find("Llama") == std::string::npos) {
        fail(path, ": no model_type and architecture '", c.architecture, "' is not LLaMA");
    }
    if (c.architecture.empty()) c.architecture = c.nested ? "unknown" : "LlamaForCausalLM";
}

// torch_dtype from the text section, else from the top level (where VLM configs keep it).
void read_torch_dtype(const nlohmann::json& json, const nlohmann::json& text, LlamaConfig& c) {
    if (auto it = text.find("torch_dtype"); it != text.end() && it->is_string())
        c.torch_dtype = it->get<std::string>();
    else if (auto top = json.find("torch_dtype"); top != json.end() && top->is_string())
        c.torch_dtype = top->get<std::string>();
}

}  // namespace

LlamaConfig config_parse(const nlohmann::json& json, const std::string& path) {
    if (!json.is_object()) fail(path, ": not a JSON object");
    LlamaConfig c;
    c.architecture = first_architecture(json);
    std::string where;
    const nlohmann::json& text = text_section(json, path, c, where);
    require_llama(text, path, where, c);
    ShapeFields shape{text, where, c};
    shape.sizes();
    read_torch_dtype(json, text, c);
    shape.heads();
    ForwardFields forward{text, where, c};
    forward.rope();
    forward.activation();
    forward.bias_flag("attention_bias", c.attention_bias);
    forward.bias_flag("mlp_bias", c.mlp_bias);
    forward.unsupported();
    c.raw = json;
    return c;
}

std::string config_canonical(const LlamaConfig& c) {
    return cat("llama layers=", c.n_layers, " d_model=", c.d_model, " d_ff=", c.d_ff, " heads=", c.n_heads,
               " kv_heads=", c.n_kv_heads, " head_dim=", c.head_dim, " vocab=", c.vocab_size,
               " eps=", c.rms_norm_eps, " rope_theta=", c.rope_theta, " tied=", c.tie_embeddings,
               c.rope_interleaved ? " rope=interleaved" : "", forward_canonical(c));
}

}  // namespace interp::model
