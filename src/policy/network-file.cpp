#include "src/policy/network-file.h"

#include <cstring>
#include <filesystem>

#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/provenance.h"
#include "src/core/safetensors.h"
#include "src/model/checkpoint.h"
#include "src/model/config.h"

namespace fs = std::filesystem;

namespace interp::policy {

namespace {

constexpr const char* kSchema = "interp.policy/1";

nlohmann::ordered_json config_json(const NetworkConfig& c, const nlohmann::ordered_json& extra) {
    nlohmann::ordered_json projector = {{"prefix_vectors", c.n_prefix},
                                        {"input_size", c.obs_dim},
                                        {"hidden_size", c.projector_hidden},
                                        {"activation", "gelu"},
                                        {"layers", "projector.fc1 -> GELU -> projector.fc2, with biases"}};
    nlohmann::ordered_json policy = {{"schema", kSchema}};
    if (c.n_prefix > 0) policy["projector"] = projector;
    if (!extra.is_null()) {
        if (!extra.is_object()) fail("policy checkpoint: the extra interp_policy entries must be a JSON object");
        for (const auto& [key, value] : extra.items()) {
            if (policy.contains(key)) fail("policy checkpoint: interp_policy key '", key, "' is written by the saver");
            policy[key] = value;
        }
    }
    return {
        {"architectures", {"LlamaForCausalLM"}},
        {"model_type", "llama"},
        {"hidden_size", c.d_model},
        {"intermediate_size", c.d_ff},
        {"num_hidden_layers", c.n_layers},
        {"num_attention_heads", c.n_heads},
        {"num_key_value_heads", c.n_kv_heads},
        {"head_dim", c.head_dim()},
        {"vocab_size", c.vocab},
        {"max_position_embeddings", c.max_positions},
        {"rms_norm_eps", c.rms_norm_eps},
        {"rope_theta", c.rope_theta},
        {"hidden_act", "silu"},
        {"tie_word_embeddings", false},
        {"bos_token_id", 1},
        {"eos_token_id", 2},
        {"torch_dtype", "float32"},
        {"interp_policy", policy},
    };
}

}  // namespace

void network_save(const Network<float>& network, const std::string& dir, const SaveOptions& options) {
    const fs::path out = fs::absolute(dir).lexically_normal();
    if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)) && !options.replace)
        fail(dir, ": exists and is not empty");
    if (!options.tokenizer.empty() && !fs::is_regular_file(options.tokenizer))
        fail(options.tokenizer, ": no such tokenizer file");
    auto config = config_json(network.config(), options.policy);
    config["provenance"] = provenance_json(this_run());  // not read: the fingerprint is of the parsed config

    AtomicFolder folder(out.string());
    const fs::path temp = folder.path();
    SafetensorsWriter writer;
    writer.set_metadata("format", "pt");
    const float* params = network.parameters().data();
    for (const auto& t : network.tensors())
        writer.add(t.name, DType::F32, t.shape,
                   [params, t](uint8_t* dst) { std::memcpy(dst, params + t.offset, t.numel * sizeof(float)); });
    writer.write((temp / "model.safetensors").string());
    json_write_file((temp / "config.json").string(), config);
    if (!options.tokenizer.empty()) fs::copy_file(options.tokenizer, temp / "tokenizer.model");

    model::Checkpoint check(temp.string());  // what the engine and every command will open
    if (check.other_tensors() != (network.config().n_prefix > 0 ? 4 : 0))
        fail(dir, ": internal error: the projector tensors did not come out as other tensors");
    folder.commit();
}

nlohmann::json network_policy_config(const std::string& dir) {
    const nlohmann::json config = json_read_file((fs::path(dir) / "config.json").string());
    auto it = config.find("interp_policy");
    return it == config.end() ? nlohmann::json::object() : *it;
}

Network<float> network_load(const std::string& dir) {
    const std::string config_path = (fs::path(dir) / "config.json").string();
    const model::LlamaConfig llama = model::config_load(config_path);
    // The training network computes plain LLaMA only: whatever the engine would refuse, or honour
    // but this network does not compute, is refused here too, never trained or run wrongly.
    if (!llama.forward_refusal.empty()) fail(llama.forward_refusal);
    if (llama.tie_embeddings)
        fail(config_path, ": tie_word_embeddings is true; the policy network has an untied lm_head");
    if (llama.activation != model::Activation::silu)
        fail(config_path, ": hidden_act '", model::activation_name(llama.activation), "': the policy network computes silu only");
    if (llama.rope_scaling.type != model::RopeScalingType::none)
        fail(config_path, ": rope_scaling '", model::rope_scaling_name(llama.rope_scaling.type),
             "': the policy network computes unscaled rope only");
    if (llama.attention_bias) fail(config_path, ": attention_bias is true; the policy network has no biases");
    if (llama.mlp_bias) fail(config_path, ": mlp_bias is true; the policy network has no biases");
    NetworkConfig c;
    c.vocab = llama.vocab_size;
    c.d_model = llama.d_model;
    c.n_layers = llama.n_layers;
    c.n_heads = llama.n_heads;
    c.n_kv_heads = llama.n_kv_heads;
    c.d_ff = llama.d_ff;
    c.max_positions = llama.max_positions;
    c.rms_norm_eps = llama.rms_norm_eps;
    c.rope_theta = llama.rope_theta;
    if (llama.head_dim * llama.n_heads != llama.d_model)
        fail(config_path, ": head_dim ", llama.head_dim, " x ", llama.n_heads, " heads is not hidden_size ",
             llama.d_model);
    if (auto policy = llama.raw.find("interp_policy"); policy != llama.raw.end()) {
        const std::string where = config_path + ": interp_policy";
        if (!policy->is_object()) fail(where, " is not an object");
        if (json_get_string(*policy, "schema", where) != kSchema)
            fail(where, ": schema '", (*policy)["schema"].get<std::string>(), "', expected '", kSchema, "'");
        if (auto p = policy->find("projector"); p != policy->end()) {
            const std::string pw = where + ".projector";
            c.n_prefix = json_get_int(*p, "prefix_vectors", pw);
            c.obs_dim = json_get_int(*p, "input_size", pw);
            c.projector_hidden = json_get_int(*p, "hidden_size", pw);
            if (json_get_string(*p, "activation", pw) != "gelu") fail(pw, ": activation must be \"gelu\"");
        }
    }
    try {
        network_config_check(c);
    } catch (const Error& e) {
        fail(config_path, ": ", e.what());
    }

    // config.json alone sizes the network: check the file against it before allocating.
    const SafetensorsFile file((fs::path(dir) / "model.safetensors").string());
    const std::vector<TensorEntry> tensors = network_layout(c);
    for (const auto& t : tensors) {
        const TensorInfo* info = file.find(t.name);
        if (!info) fail(file.path(), ": missing tensor '", t.name, "'");
        if (info->dtype != DType::F32)
            fail(file.path(), ": tensor '", t.name, "': dtype ", dtype_name(info->dtype), ", expected F32");
        if (info->shape != t.shape)
            fail(file.path(), ": tensor '", t.name, "': shape ", shape_string(info->shape),
                 ", but config.json implies ", shape_string(t.shape));
    }
    Network<float> network(c);
    for (const auto& t : tensors)
        std::memcpy(network.parameters().data() + t.offset, file.data(*file.find(t.name)), t.numel * sizeof(float));
    return network;
}

}  // namespace interp::policy
