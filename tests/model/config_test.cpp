#include "src/model/config.h"

#include <algorithm>

#include <doctest/doctest.h>

#include "src/core/error.h"

using namespace interp;
using namespace interp::model;
using nlohmann::json;

namespace {

std::string error_of(const json& j) {
    try {
        config_parse(j, "config.json");
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

bool defaulted(const LlamaConfig& c, const std::string& key) {
    return std::find(c.defaulted.begin(), c.defaulted.end(), key) != c.defaulted.end();
}

}  // namespace

TEST_CASE("config: a plain LLaMA-2 config.json") {
    const json j = json::parse(R"({
      "architectures": ["LlamaForCausalLM"], "model_type": "llama", "hidden_size": 4096,
      "intermediate_size": 11008, "num_hidden_layers": 32, "num_attention_heads": 32,
      "num_key_value_heads": 32, "vocab_size": 32000, "max_position_embeddings": 4096,
      "rms_norm_eps": 1e-05, "rope_theta": 10000.0, "tie_word_embeddings": false, "torch_dtype": "float16",
      "hidden_act": "silu", "rope_scaling": null, "attention_bias": false})");
    LlamaConfig c = config_parse(j, "config.json");
    CHECK(c.architecture == "LlamaForCausalLM");
    CHECK_FALSE(c.nested);
    CHECK(c.n_layers == 32);
    CHECK(c.head_dim == 128);
    CHECK(c.max_positions == 4096);
    CHECK(c.rms_norm_eps == doctest::Approx(1e-5));
    CHECK(c.torch_dtype == "float16");
    CHECK(c.defaulted.empty());
}

TEST_CASE("config: OpenVLA's text_config names only a few fields — the rest take LlamaConfig defaults") {
    // The shape of openvla-7b's config.json: the LLaMA-2 backbone is given by its defaults.
    const json j = json::parse(R"({
      "architectures": ["OpenVLAForActionPrediction"], "model_type": "openvla", "n_action_bins": 256,
      "pad_to_multiple_of": 64, "pad_token_id": 32000, "torch_dtype": "bfloat16",
      "text_config": {"model_type": "llama", "pad_token_id": 32000, "torch_dtype": "bfloat16", "vocab_size": 32064},
      "norm_stats": {"bridge_orig": {"action": {"q01": [0], "q99": [1], "mask": [true]}}}})");
    LlamaConfig c = config_parse(j, "config.json");
    CHECK(c.architecture == "OpenVLAForActionPrediction");
    CHECK(c.nested);
    CHECK(c.vocab_size == 32064);
    CHECK(c.d_model == 4096);
    CHECK(c.d_ff == 11008);
    CHECK(c.n_layers == 32);
    CHECK(c.n_kv_heads == 32);
    CHECK(c.rms_norm_eps == doctest::Approx(1e-6));
    CHECK(c.torch_dtype == "bfloat16");
    CHECK(defaulted(c, "hidden_size"));
    CHECK_FALSE(defaulted(c, "vocab_size"));
    CHECK(c.raw.contains("norm_stats"));
}

TEST_CASE("config: grouped-query attention and an explicit head_dim") {
    LlamaConfig c = config_parse(json::parse(R"({"model_type":"llama","hidden_size":64,"num_attention_heads":8,
        "num_key_value_heads":2,"head_dim":16,"intermediate_size":128,"num_hidden_layers":2,"vocab_size":500})"),
                                 "config.json");
    CHECK(c.n_kv_heads == 2);
    CHECK(c.head_dim == 16);
}

TEST_CASE("config: invalid configs are refused with the file and field named") {
    CHECK(error_of(json::parse(R"({"model_type":"gpt2"})")).find("config.json: model_type \"gpt2\" is not a LLaMA") == 0);
    CHECK(error_of(json::parse(R"({"model_type":"llama","hidden_size":0})")) ==
          "config.json: 'hidden_size' must be positive, not 0");
    CHECK(error_of(json::parse(R"({"model_type":"llama","hidden_size":"big"})")) ==
          "config.json: 'hidden_size' must be an integer, not \"big\"");
    CHECK(error_of(json::parse(R"({"model_type":"llama","hidden_size":100,"num_attention_heads":3})")) ==
          "config.json: hidden_size 100 is not a multiple of num_attention_heads 3");
    CHECK(error_of(json::parse(R"({"model_type":"llama","num_attention_heads":32,"num_key_value_heads":5})")) ==
          "config.json: num_attention_heads 32 is not a multiple of num_key_value_heads 5");
    CHECK(error_of(json::parse(R"({"text_config":{"model_type":"llama","vocab_size":-1}})")) ==
          "config.json: text_config: 'vocab_size' must be positive, not -1");
    CHECK(error_of(json::parse("[1]")) == "config.json: not a JSON object");
}

TEST_CASE("config: the forward-pass fields transformers honours are read, in every spelling") {
    auto parse = [](const std::string& fields) {
        return config_parse(json::parse(R"({"model_type":"llama","hidden_size":64,"num_attention_heads":4,)" + fields + "}"),
                            "config.json");
    };
    LlamaConfig c = parse(R"("hidden_act":"gelu_pytorch_tanh","attention_bias":true,"mlp_bias":false,
        "rope_scaling":{"rope_type":"llama3","factor":8.0,"low_freq_factor":1.0,"high_freq_factor":4.0,
                        "original_max_position_embeddings":8192})");
    CHECK(c.forward_refusal.empty());
    CHECK(c.activation == Activation::gelu_tanh);
    CHECK(c.attention_bias);
    CHECK_FALSE(c.mlp_bias);
    CHECK(c.rope_scaling.type == RopeScalingType::llama3);
    CHECK(c.rope_scaling.factor == 8.0);
    CHECK(c.rope_scaling.high_freq_factor == 4.0);
    CHECK(c.rope_scaling.original_max_positions == 8192);

    c = parse(R"("rope_scaling":{"type":"linear","factor":2})");
    CHECK(c.rope_scaling.type == RopeScalingType::linear);
    CHECK(c.rope_scaling.factor == 2.0);
    c = parse(R"("rope_scaling":{"type":"dynamic","rope_type":"dynamic","factor":2.0,"original_max_position_embeddings":4096})");
    CHECK(c.rope_scaling.type == RopeScalingType::dynamic);
    CHECK(c.forward_refusal.empty());
    c = parse(R"("rope_scaling":null,"rope_theta":500000.0)");
    CHECK(c.rope_scaling.type == RopeScalingType::none);
    // transformers 5 writes rope_parameters, with rope_theta inside.
    c = parse(R"("rope_parameters":{"rope_type":"default","rope_theta":500000.0})");
    CHECK(c.rope_scaling.type == RopeScalingType::none);
    CHECK(c.rope_theta == 500000.0);
    CHECK_FALSE(defaulted(c, "rope_theta"));
    CHECK(defaulted(c, "hidden_act"));
    CHECK(c.activation == Activation::silu);

    // The fingerprint's line grows only for models that differ from plain LLaMA.
    const std::string plain = config_canonical(parse(R"("hidden_act":"silu")"));
    CHECK(plain.find("act=") == std::string::npos);
    CHECK(plain.find("rope_scaling") == std::string::npos);
    CHECK(config_canonical(parse(R"("hidden_act":"relu")")) == plain + " act=relu");
    CHECK(config_canonical(parse(R"("mlp_bias":true)")) == plain + " mlp_bias");
}

TEST_CASE("config: a forward-pass value interp does not compute is kept as the refusal, not thrown") {
    auto refusal = [](const std::string& fields) {
        return config_parse(json::parse(R"({"model_type":"llama",)" + fields + "}"), "config.json").forward_refusal;
    };
    CHECK(refusal(R"("rope_scaling":{"rope_type":"yarn","factor":4.0})") ==
          "config.json: rope_scaling: rope_type \"yarn\" is not computed by interp's forward pass (default, linear, "
          "dynamic and llama3 are)");
    CHECK(refusal(R"("rope_scaling":{"factor":4.0})") == "config.json: rope_scaling: no 'rope_type' (or 'type')");
    CHECK(refusal(R"("rope_scaling":"linear")") == "config.json: rope_scaling \"linear\" is not a JSON object");
    CHECK(refusal(R"("rope_scaling":{"type":"linear","factor":"big"})") ==
          "config.json: rope_scaling: 'factor' must be a finite number, not \"big\"");
    CHECK(refusal(R"("rope_scaling":{"rope_type":"llama3","factor":8,"low_freq_factor":4,"high_freq_factor":1,
                     "original_max_position_embeddings":8192})") ==
          "config.json: rope_scaling: 'high_freq_factor' 1 must exceed 'low_freq_factor' 4");
    CHECK(refusal(R"("hidden_act":"tanh")").find("config.json: hidden_act \"tanh\" is not computed") == 0);
    CHECK(refusal(R"("mlp_bias":1)") == "config.json: mlp_bias 1 is not true or false");
    CHECK(refusal(R"("quantization_config":{"quant_method":"awq"})").find("quantization_config quant_method \"awq\"") !=
          std::string::npos);
    CHECK(refusal(R"("partial_rotary_factor":1.0,"pretraining_tp":2,"attention_dropout":0.1)").empty());
    // The first refusal is the one reported.
    CHECK(refusal(R"("hidden_act":"tanh","rope_scaling":{"rope_type":"yarn","factor":4.0})").find("rope_scaling") !=
          std::string::npos);
}
