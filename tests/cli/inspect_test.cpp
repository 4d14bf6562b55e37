// interp inspect through the real binary: output on good checkpoints, and for every kind of bad
// input one line on stderr naming the file and the tensor, exit status 1, nothing on stdout.
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"

using nlohmann::json;
using test::fs::path;

namespace {

// Replaces the JSON header of a safetensors file, keeping its data section as it was.
void edit_header(const path& file, const std::function<void(json&)>& edit) {
    std::string bytes = test::read_file(file);
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);
    json header = json::parse(bytes.substr(8, n));
    edit(header);
    test::write_file(file, test::safetensors_bytes(header.dump(), bytes.substr(8 + n)));
}

void edit_json(const path& file, const std::function<void(json&)>& edit) {
    json j = json::parse(test::read_file(file));
    edit(j);
    test::write_file(file, j.dump(2));
}

const std::string down1 = "model.layers.1.mlp.down_proj.weight";

// Writes a small OpenVLA-style checkpoint (bf16, 3 shards, 2 layers of 32 x 64) with the CLI and
// returns `interp inspect` run on it with `inspect_args`.
test::RunResult synth_openvla_and_inspect(const path& m, const std::string& synth_args, const std::string& inspect_args) {
    auto s = test::run_interp("synth " + test::quote(m.string()) +
                              " --layout openvla --dtype bf16 --shards 3 --layers 2 --d-model 32 --d-ff 64 --quiet " +
                              synth_args);
    REQUIRE_MESSAGE(s.status == 0, s.err);
    auto r = test::run_interp("inspect " + inspect_args + " " + test::quote(m.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return r;
}

}  // namespace

TEST_CASE("cli: --help for the program and every subcommand") {
    for (const char* args : {"--help", "inspect --help", "synth --help"}) {
        const std::string line = args;
        CAPTURE(line);
        auto r = test::run_interp(line);
        CHECK(r.status == 0);
        CHECK(r.out.find("Usage") != std::string::npos);
    }
    auto r = test::run_interp("");
    CHECK(r.status != 0);
    CHECK(r.err.find("subcommand") != std::string::npos);
}

TEST_CASE("cli: inspect a plain f32 checkpoint") {
    test::TempDir dir;
    auto p = test::small_params();
    test::synth(dir / "m", p);
    auto r = test::run_interp("inspect " + test::quote((dir / "m").string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.err.empty());
    for (const char* expected : {"LlamaForCausalLM", "layers        2", "d_model       32", "d_ff          64",
                                 "vocab         512 rows", "dtype         F32", "synthetic", "check         ok"})
        CHECK_MESSAGE(r.out.find(expected) != std::string::npos, expected);

    r = test::run_interp("inspect --json " + test::quote((dir / "m").string()));
    REQUIRE(r.status == 0);
    json j = json::parse(r.out);
    CHECK(j["architecture"] == "LlamaForCausalLM");
    CHECK(j["tensor_prefix"] == "");
    CHECK(j["llama_config"] == "top level");
    CHECK(j["layers"] == 2);
    CHECK(j["heads"] == 4);
    CHECK(j["vocab_rows"] == 512);
    CHECK(j["dtype"] == "F32");
    CHECK(j["parameters"] == 2 * 512 * 32 + 32 + 2 * (2 * 32 + 4 * 32 * 32 + 3 * 32 * 64));
    CHECK(j["shards"].size() == 1);
    CHECK(j["check"]["ok"] == true);
}

TEST_CASE("cli: inspect a sharded bf16 OpenVLA-style checkpoint written by interp synth") {
    test::TempDir dir;
    const auto m = dir / "vla";
    auto r = synth_openvla_and_inspect(m, "--vocab 512 --plant up@1:3", "--json");
    json j = json::parse(r.out);
    CHECK(j["architecture"] == "OpenVLAForActionPrediction");
    CHECK(j["tensor_prefix"] == "language_model.");
    CHECK(j["llama_config"] == "text_config");
    CHECK(j["vocab_rows"] == 576);
    CHECK(j["tokenizer_pieces"] == 512);
    CHECK(j["dtype"] == "BF16");
    CHECK(j["shards"].size() == 3);
    // The image path: DINOv2-like 5 + 3 blocks x 14 + final norm 2 = 49; SigLIP-like 3 + 3 x 12 +
    // 2 + attention pool 13 = 54; projector 6.
    CHECK(j["other_tensors"] == 109);
    CHECK(j["vision"]["unused_tensors"].size() == 43);  // both final norms, the pool, each tower's last block
    CHECK(j["synthetic"] == true);
    r = test::run_interp("inspect " + test::quote(m.string()));
    CHECK(r.out.find("512 tokenizer pieces + 64 padding rows") != std::string::npos);
    CHECK(r.out.find("model-00003-of-00003.safetensors") != std::string::npos);
}

TEST_CASE("cli: inspect an OpenVLA-style checkpoint with OpenVLA's 32000 pieces padded to 32064 rows") {
    test::TempDir dir;
    auto r = synth_openvla_and_inspect(dir / "vla", "--vocab 32000", "");
    CHECK(r.out.find("vocab         32064 rows  (32000 tokenizer pieces + 64 padding rows)") != std::string::npos);
    CHECK(r.out.find("tensor names  prefix 'language_model.'") != std::string::npos);
    CHECK(r.out.find("LLaMA backbone config under text_config") != std::string::npos);
    CHECK(r.out.find("dtype         BF16") != std::string::npos);
    CHECK(r.out.find("shards        3  (through model.safetensors.index.json)") != std::string::npos);
}

TEST_CASE("cli: a checkpoint without tokenizer.model is inspected with one warning") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    test::fs::remove(dir / "m" / "tokenizer.model");
    auto r = test::run_interp("inspect " + test::quote((dir / "m").string()));
    CHECK(r.status == 0);
    CHECK(test::line_count(r.err) == 1);
    CHECK(r.err.find("warning: " + (dir / "m").string() + ": no tokenizer.model; token ids print as <id>") !=
          std::string::npos);
    CHECK(r.out.find("none (ids print as <id>)") != std::string::npos);
}

TEST_CASE("cli: every bad input gets one line naming the file and the fault, and exit status 1") {
    struct Case {
        const char* what;
        bool sharded;
        std::function<void(const path& m)> corrupt;
        std::string file;     // expected at the start of the message, relative to the model folder
        std::string message;  // expected after it
    };
    const std::string shard2 = "model-00002-of-00003.safetensors";
    const std::vector<Case> cases = {
        {"truncated file", false, [](const path& m) { test::write_file(m / "model.safetensors", std::string("\x10\x00\x00", 3)); },
         "model.safetensors", ": truncated: 3 bytes"},
        {"header length past the end", false,
         [](const path& m) {
             std::string b = test::read_file(m / "model.safetensors");
             b[6] = '\x01';  // a header length of 2^48 and more
             test::write_file(m / "model.safetensors", b);
         },
         "model.safetensors", ": header length "},
        {"header not JSON", false,
         [](const path& m) {
             std::string b = test::read_file(m / "model.safetensors");
             b[8] = '#';
             test::write_file(m / "model.safetensors", b);
         },
         "model.safetensors", ": header is not valid JSON: "},
        {"header not an object", false,
         [](const path& m) { edit_header(m / "model.safetensors", [](json& h) { h = json::array({1, 2}); }); },
         "model.safetensors", ": header is not a JSON object"},
        {"data_offsets overlapping", false,
         [&](const path& m) {
             edit_header(m / "model.safetensors", [&](json& h) {
                 auto& off = h[down1]["data_offsets"];
                 off = {off[0].get<uint64_t>() - 4, off[1].get<uint64_t>() - 4};
             });
         },
         "model.safetensors", ": tensor '" + down1 + "': data_offsets ["},
        {"data_offsets out of order", false,
         [&](const path& m) {
             edit_header(m / "model.safetensors", [&](json& h) {
                 auto& off = h[down1]["data_offsets"];
                 off = {off[1], off[0]};
             });
         },
         "model.safetensors", ": tensor '" + down1 + "': data_offsets ["},
        {"data_offsets past the end", false,
         [](const path& m) {
             std::string b = test::read_file(m / "model.safetensors");
             test::write_file(m / "model.safetensors", b.substr(0, b.size() - 100));
         },
         "model.safetensors", ": tensor 'lm_head.weight': data_offsets ["},
        {"shape x dtype size mismatch", false,
         [&](const path& m) { edit_header(m / "model.safetensors", [&](json& h) { h[down1]["shape"] = {32, 32}; }); },
         "model.safetensors", ": tensor '" + down1 + "': shape [32, 32] of F32 is 4096 bytes but data_offsets"},
        {"unknown dtype", false,
         [&](const path& m) { edit_header(m / "model.safetensors", [&](json& h) { h[down1]["dtype"] = "Q4_K"; }); },
         "model.safetensors", ": tensor '" + down1 + "': unknown dtype 'Q4_K'"},
        {"missing tensor", false,
         [&](const path& m) { edit_header(m / "model.safetensors", [&](json& h) { h.erase(down1); }); }, "",
         ": missing tensor '" + down1 + "' (config.json says num_hidden_layers = 2)"},
        {"integer weights", false,
         [&](const path& m) { edit_header(m / "model.safetensors", [&](json& h) { h[down1]["dtype"] = "I32"; }); },
         "model.safetensors", ": tensor '" + down1 + "': dtype I32, expected F32, F16 or BF16"},
        {"config disagrees with shapes", false,
         [](const path& m) { edit_json(m / "config.json", [](json& c) { c["intermediate_size"] = 48; }); },
         "model.safetensors", ": tensor 'model.layers.0.mlp.gate_proj.weight': shape [64, 32], but config.json implies [48, 32]"},
        {"config with too many layers", false,
         [](const path& m) { edit_json(m / "config.json", [](json& c) { c["num_hidden_layers"] = 3; }); }, "",
         ": missing tensor 'model.layers.2.input_layernorm.weight' (config.json says num_hidden_layers = 3)"},
        {"config not JSON", false, [](const path& m) { test::write_file(m / "config.json", "{\"hidden_size\": "); },
         "config.json", ": not valid JSON: "},
        {"no config.json", false, [](const path& m) { test::fs::remove(m / "config.json"); }, "",
         ": no config.json (is this a Hugging Face checkpoint folder?)"},
        {"no weights", false, [](const path& m) { test::fs::remove(m / "model.safetensors"); }, "",
         ": no model.safetensors or model.safetensors.index.json"},
        {"shard index names a missing file", true, [&](const path& m) { test::fs::remove(m / shard2); },
         "model.safetensors.index.json", ": shard '" + shard2 + "' (holding tensor '"},
        {"shard index names a file the file system refuses", true,
         [&](const path& m) {
             edit_json(m / "model.safetensors.index.json",
                       [&](json& i) { i["weight_map"]["language_model.model.norm.weight"] = std::string(300, 'w'); });
         },
         "model.safetensors.index.json",
         ": shard '" + std::string(300, 'w') + "' (holding tensor 'language_model.model.norm.weight') cannot be opened: "},
        {"shard index names a tensor its shard lacks", true,
         [&](const path& m) {
             edit_json(m / "model.safetensors.index.json",
                       [&](json& i) { i["weight_map"]["language_model.model.norm.weight"] = "model-00001-of-00003.safetensors"; });
         },
         "model-00001-of-00003.safetensors",
         ": tensor 'language_model.model.norm.weight' listed in model.safetensors.index.json is not in this shard"},
        {"corrupt tokenizer", false, [](const path& m) { test::write_file(m / "tokenizer.model", "garbage"); },
         "tokenizer.model", ": not a SentencePiece model"},
    };
    test::TempDir dir;
    auto plain = test::small_params();
    auto sharded = test::small_params();
    sharded.layout = interp::model::SynthLayout::openvla;
    sharded.shards = 3;
    test::synth(dir / "plain", plain);
    test::synth(dir / "sharded", sharded);
    for (const auto& c : cases) {
        const std::string what = c.what;
        CAPTURE(what);
        const path m = dir / "case";
        test::fs::remove_all(m);
        test::fs::copy(dir / (c.sharded ? "sharded" : "plain"), m);
        c.corrupt(m);
        auto r = test::run_interp("inspect " + test::quote(m.string()));
        CHECK(r.status == 1);
        CHECK(r.out.empty());
        CHECK(test::line_count(r.err) == 1);
        const std::string expected = "interp: " + (c.file.empty() ? m.string() : (m / c.file).string()) + c.message;
        CHECK_MESSAGE(r.err.rfind(expected, 0) == 0, "got: " << r.err << "expected: " << expected);
    }
}

namespace {

// Appends a tensor of zeros to a safetensors file, after the data that is there.
void add_tensor(const path& file, const std::string& name, int64_t elements) {
    std::string bytes = test::read_file(file);
    uint64_t n = 0;
    for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);
    json header = json::parse(bytes.substr(8, n));
    std::string data = bytes.substr(8 + n);
    header[name] = {{"dtype", "F32"}, {"shape", {elements}}, {"data_offsets", {data.size(), data.size() + 4 * elements}}};
    data.append(4 * elements, '\0');
    test::write_file(file, test::safetensors_bytes(header.dump(), data));
}

}  // namespace

TEST_CASE("cli: inspect shows rope scaling, biases and activation in text and --json") {
    test::TempDir dir;
    const auto m = dir / "m";
    const json fields = {{"head_dim", 8}, {"attention_bias", true}, {"mlp_bias", true}, {"hidden_act", "gelu"},
                         {"max_position_embeddings", 131072},
                         {"rope_scaling", {{"rope_type", "llama3"}, {"factor", 8.0}, {"low_freq_factor", 1.0},
                                           {"high_freq_factor", 4.0}, {"original_max_position_embeddings", 8192}}}};
    auto w = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/model/write_checkpoint.py") + " " +
                       test::quote(m.string()) + " f32 1 llama " + test::quote(fields.dump()));
    REQUIRE_MESSAGE(w.status == 0, w.err);
    auto r = test::run_interp("inspect " + test::quote(m.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    for (const char* expected : {"rope scaling  llama3 ×8 (low 1, high 4, original 8192)\n", "biases        attention, mlp\n",
                                 "activation    gelu\n", "head_dim 8)"})
        CHECK_MESSAGE(r.out.find(expected) != std::string::npos, expected);
    r = test::run_interp("inspect --json " + test::quote(m.string()));
    REQUIRE(r.status == 0);
    const json j = json::parse(r.out);
    CHECK(j["rope_scaling"] == json({{"type", "llama3"}, {"factor", 8.0}, {"low_freq_factor", 1.0}, {"high_freq_factor", 4.0},
                                     {"original_max_position_embeddings", 8192}}));
    CHECK(j["biases"] == json({"attention", "mlp"}));
    CHECK(j["activation"] == "gelu");
    CHECK(j["check"]["tensors_checked"] == 3 + 2 * (9 + 7));

    // Plain LLaMA, and the other spellings of the honoured kinds.
    test::synth(dir / "plain", test::small_params());
    r = test::run_interp("inspect " + test::quote((dir / "plain").string()));
    for (const char* expected : {"rope scaling  none\n", "biases        none\n", "activation    silu\n"})
        CHECK_MESSAGE(r.out.find(expected) != std::string::npos, expected);
    r = test::run_interp("inspect --json " + test::quote((dir / "plain").string()));
    CHECK(json::parse(r.out)["rope_scaling"].is_null());
    CHECK(json::parse(r.out)["biases"] == json::array());
    struct Spelling {
        json rope_scaling;
        const char* shown;
    };
    for (const Spelling& s : std::vector<Spelling>{{{{"type", "linear"}, {"factor", 4}}, "linear ×4\n"},
                                                   {{{"type", "dynamic"}, {"factor", 2.0}}, "dynamic ×2 (NTK past max_position_embeddings 2048)\n"},
                                                   {{{"rope_type", "default"}}, "none\n"}}) {
        edit_json(dir / "plain" / "config.json", [&](json& c) { c["rope_scaling"] = s.rope_scaling; });
        r = test::run_interp("inspect " + test::quote((dir / "plain").string()));
        CHECK_MESSAGE(r.out.find(std::string("rope scaling  ") + s.shown) != std::string::npos, r.out);
    }
}

TEST_CASE("cli: every forward-pass field or tensor interp does not compute is refused in one line by inspect and forward, "
          "while project warns once and goes on") {
    struct Case {
        const char* what;
        std::function<void(const path& m)> change;
        std::string file;     // relative to the model folder
        std::string message;  // after "FILE: "
    };
    const std::string q_bias = "model.layers.1.self_attn.q_proj.bias", up_bias = "model.layers.0.mlp.up_proj.bias";
    auto config = [](std::function<void(json&)> edit) {
        return [edit](const path& m) { edit_json(m / "config.json", edit); };
    };
    const std::vector<Case> cases = {
        {"yarn", config([](json& c) { c["rope_scaling"] = {{"rope_type", "yarn"}, {"factor", 4.0}}; }), "config.json",
         "rope_scaling: rope_type \"yarn\" is not computed by interp's forward pass (default, linear, dynamic and llama3 are)"},
        {"longrope, 'type' spelling",
         config([](json& c) { c["rope_scaling"] = {{"type", "longrope"}, {"short_factor", {1}}, {"long_factor", {2}}}; }),
         "config.json", "rope_scaling: rope_type \"longrope\" is not computed"},
        {"llama3 without low_freq_factor",
         config([](json& c) {
             c["rope_scaling"] = {{"rope_type", "llama3"}, {"factor", 8.0}, {"high_freq_factor", 4.0},
                                  {"original_max_position_embeddings", 8192}};
         }),
         "config.json", "rope_scaling: 'low_freq_factor' is missing"},
        {"linear with a zero factor", config([](json& c) { c["rope_scaling"] = {{"type", "linear"}, {"factor", 0}}; }),
         "config.json", "rope_scaling: 'factor' must be positive, not 0"},
        {"type and rope_type disagree",
         config([](json& c) { c["rope_scaling"] = {{"type", "linear"}, {"rope_type", "dynamic"}, {"factor", 2.0}}; }),
         "config.json", "rope_scaling: 'type' \"linear\" and 'rope_type' \"dynamic\" disagree"},
        {"rope_scaling and rope_parameters",
         config([](json& c) {
             c["rope_scaling"] = {{"type", "linear"}, {"factor", 2.0}};
             c["rope_parameters"] = {{"rope_type", "default"}, {"rope_theta", 10000.0}};
         }),
         "config.json", "both rope_scaling and rope_parameters are set"},
        {"unknown hidden_act", config([](json& c) { c["hidden_act"] = "swiglu"; }), "config.json",
         "hidden_act \"swiglu\" is not computed by interp's forward pass (silu, gelu, gelu_pytorch_tanh and relu are)"},
        {"attention_bias not a flag", config([](json& c) { c["attention_bias"] = "yes"; }), "config.json",
         "attention_bias \"yes\" is not true or false"},
        {"quantized", config([](json& c) { c["quantization_config"] = {{"quant_method", "gptq"}, {"bits", 4}}; }),
         "config.json", "quantization_config quant_method \"gptq\": interp's forward pass reads unquantized"},
        {"partial rotary", config([](json& c) { c["partial_rotary_factor"] = 0.5; }), "config.json",
         "partial_rotary_factor 0.5 is not computed"},
        {"an attention bias with attention_bias off",
         [&](const path& m) { add_tensor(m / "model.safetensors", q_bias, 32); }, "model.safetensors",
         "tensor '" + q_bias + "' is a bias, but config.json has attention_bias false: the forward pass would leave it out"},
        {"an MLP bias with mlp_bias absent", [&](const path& m) { add_tensor(m / "model.safetensors", up_bias, 64); },
         "model.safetensors", "tensor '" + up_bias + "' is a bias, but config.json has mlp_bias false"},
        {"tied embeddings, but a different lm_head", config([](json& c) { c["tie_word_embeddings"] = true; }),
         "model.safetensors",
         "tensor 'lm_head.weight' differs from embed_tokens, but config.json has tie_word_embeddings true (transformers "
         "would use embed_tokens)"},
        {"a tensor of the LLaMA part nothing reads",
         [](const path& m) { add_tensor(m / "model.safetensors", "model.layers.0.self_attn.q_norm.weight", 8); },
         "model.safetensors", "tensor 'model.layers.0.self_attn.q_norm.weight' is not one interp's forward pass reads"},
    };
    test::TempDir dir;
    auto p = test::small_params();
    test::synth(dir / "plain", p);
    for (const auto& c : cases) {
        const std::string what = c.what;
        CAPTURE(what);
        const path m = dir / "case";
        test::fs::remove_all(m);
        test::fs::copy(dir / "plain", m);
        c.change(m);
        const std::string expected = "interp: " + (m / c.file).string() + ": " + c.message;
        for (const char* command : {"inspect", "inspect --json", "forward --ids 1,40"}) {
            CAPTURE(command);
            auto r = test::run_interp(std::string(command) + " " + test::quote(m.string()));
            CHECK(r.status == 1);
            CHECK(r.out.empty());
            CHECK(test::line_count(r.err) == 1);
            CHECK_MESSAGE(r.err.rfind(expected, 0) == 0, "got: " << r.err << "expected: " << expected);
        }
        auto r = test::run_interp("project --quiet --k 3 --out " + test::quote((dir / "cache.safetensors").string()) + " " +
                                  test::quote(m.string()));
        CHECK_MESSAGE(r.status == 0, r.err);
        CHECK(test::line_count(r.err) == 1);
        CHECK(r.err.rfind("interp: warning: " + (m / c.file).string() + ": " + c.message, 0) == 0);
        CHECK(r.err.find("; the forward pass refuses this model, but project reads only down_proj, lm_head, embed_tokens "
                         "and model.norm, and goes on") != std::string::npos);
        CHECK(test::fs::exists(dir / "cache.safetensors"));
        test::fs::remove(dir / "cache.safetensors");
    }

    // The LLaMA config under OpenVLA's text_config is named as such.
    auto vla = test::small_params();
    vla.layout = interp::model::SynthLayout::openvla;
    test::synth(dir / "vla", vla);
    edit_json(dir / "vla" / "config.json", [](json& c) { c["text_config"]["hidden_act"] = "gelu_new"; });
    auto r = test::run_interp("inspect " + test::quote((dir / "vla").string()));
    CHECK(r.status == 1);
    CHECK(r.err == "interp: " + (dir / "vla" / "config.json").string() +
                       ": text_config: hidden_act \"gelu_new\" is not computed by interp's forward pass (silu, gelu, "
                       "gelu_pytorch_tanh and relu are)\n");
}
