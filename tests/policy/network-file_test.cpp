// The policy network's checkpoint folder: it reads back byte for byte, opens as a model::Checkpoint
// with the projector among the other tensors, and the engine (src/model/engine.h) computes the
// same logits from it as the training forward pass did, for tokens alone and with the projected
// prefix, in one prefill and with KV-cache decoding.
#include "src/policy/network-file.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <doctest/doctest.h>

#include "helpers.h"
#include "policy/gradcheck.h"
#include "src/core/json-file.h"
#include "src/core/safetensors.h"
#include "src/model/engine.h"

using namespace interp;
using namespace interp::model;
using namespace interp::policy;

namespace {

NetworkConfig small_config(int64_t n_prefix) {
    NetworkConfig c;
    c.vocab = 512;  // the pieces of test::small_params()'s tokenizer
    c.d_model = 32;
    c.n_layers = 2;
    c.n_heads = 4;
    c.n_kv_heads = 2;
    c.d_ff = 64;
    c.max_positions = 64;
    if (n_prefix > 0) {
        c.n_prefix = n_prefix;
        c.obs_dim = 6;
        c.projector_hidden = 24;
    }
    return c;
}

// Weights of unit-ish scale, so that the logits spread over several units and every layer
// matters (init()'s 0.02 would leave them all near 0).
void randomise(Network<float>& net, uint64_t seed) {
    const auto v = test::random_values(static_cast<int64_t>(net.parameters().size()), seed, 0.15);
    net.parameters().assign(v.begin(), v.end());
    for (const auto& t : net.tensors())
        if (t.name.find("norm") != std::string::npos)
            for (int64_t i = 0; i < t.numel; ++i) net.parameters()[t.offset + i] += 1.0f;
}

// The tokenizer of a small synthetic checkpoint, made once.
const std::string& tokenizer_path() {
    static test::TempDir dir;
    static const std::string path = [] {
        test::synth(dir / "synth", test::small_params());
        return (dir / "synth" / "tokenizer.model").string();
    }();
    return path;
}

}  // namespace

TEST_CASE("policy checkpoint: saved, read back byte for byte, and opened as an HF checkpoint") {
    test::TempDir dir;
    Network<float> net(small_config(3));
    net.init(1000);
    SaveOptions options;
    options.tokenizer = tokenizer_path();
    options.policy = {{"observation", {{"note", "a caller's layout"}}}};
    network_save(net, (dir / "policy").string(), options);

    const Network<float> back = network_load((dir / "policy").string());
    CHECK(back.config().n_prefix == 3);
    CHECK(back.config().obs_dim == 6);
    CHECK(back.config().projector_hidden == 24);
    CHECK(back.config().n_kv_heads == 2);
    REQUIRE(back.parameters().size() == net.parameters().size());
    CHECK(std::memcmp(back.parameters().data(), net.parameters().data(), net.parameters().size() * 4) == 0);
    CHECK(network_policy_config((dir / "policy").string())["observation"]["note"] == "a caller's layout");

    Checkpoint ck((dir / "policy").string());
    CHECK(ck.other_tensors() == 4);
    CHECK(ck.tokenizer().size() == 512);
    CHECK(ck.parameter_count() + 24 * 6 + 24 + 32 * 24 + 32 == net.parameters().size());
    const auto inspect = test::run_interp("inspect " + test::quote((dir / "policy").string()));
    CHECK(inspect.status == 0);
    CHECK(inspect.out.find("plus 4 other tensors") != std::string::npos);

    // An existing folder is not overwritten unless asked.
    CHECK(test::error_of([&] { network_save(net, (dir / "policy").string()); }).find("exists and is not empty") !=
          std::string::npos);
    options.replace = true;
    network_save(net, (dir / "policy").string(), options);
}

TEST_CASE(
    "policy checkpoint: a folder without the projector or with a wrong shape is refused, naming file and tensor") {
    test::TempDir dir;
    Network<float> net(small_config(2));
    net.init(1);
    SaveOptions options;
    options.tokenizer = tokenizer_path();
    network_save(net, (dir / "p").string(), options);
    const std::string st = (dir / "p" / "model.safetensors").string();
    // Rewrite the file without projector.fc2.bias.
    {
        const SafetensorsFile file(st);
        SafetensorsWriter w;
        std::vector<std::vector<uint8_t>> keep;
        keep.reserve(file.tensors().size());  // the fills below point at its elements
        for (const auto& t : file.tensors()) {
            if (t.name == "projector.fc2.bias") continue;
            keep.emplace_back(file.data(t), file.data(t) + t.nbytes());
            const auto* bytes = &keep.back();
            w.add(t.name, t.dtype, t.shape, [bytes](uint8_t* dst) { std::memcpy(dst, bytes->data(), bytes->size()); });
        }
        w.write(st + ".new");
    }
    test::fs::rename(st + ".new", st);
    CHECK(test::error_of([&] { network_load((dir / "p").string()); }) == st + ": missing tensor 'projector.fc2.bias'");

    Network<float> other(small_config(0));
    network_save(other, (dir / "q").string(), options);
    CHECK(network_policy_config((dir / "q").string()).contains("projector") == false);
    test::fs::copy_file((dir / "p" / "config.json"), (dir / "q" / "config.json"),
                        test::fs::copy_options::overwrite_existing);
    CHECK(test::error_of([&] { network_load((dir / "q").string()); }).find("missing tensor 'projector.fc1.weight'") !=
          std::string::npos);
}

TEST_CASE("policy checkpoint: a config the network does not compute is refused in one line naming the field") {
    test::TempDir dir;
    Network<float> net(small_config(0));
    net.init(1);
    SaveOptions options;
    options.tokenizer = tokenizer_path();
    network_save(net, (dir / "p").string(), options);
    const std::string config_path = (dir / "p" / "config.json").string();
    const nlohmann::json original = json_read_file(config_path);
    struct Variant {
        const char* field;
        nlohmann::json value;
        const char* expected;  // in the error line
    };
    const Variant variants[] = {
        {"hidden_act", "gelu", "hidden_act 'gelu'"},
        {"rope_scaling", {{"type", "linear"}, {"factor", 2.0}}, "rope_scaling 'linear'"},
        {"rope_scaling", {{"rope_type", "yarn"}, {"factor", 2.0}}, "yarn"},
        {"attention_bias", true, "attention_bias"},
        {"mlp_bias", true, "mlp_bias"},
    };
    for (const Variant& v : variants) {
        CAPTURE(v.field);
        nlohmann::json edited = original;
        edited[v.field] = v.value;
        json_write_file(config_path, edited);
        const std::string error = test::error_of([&] { network_load((dir / "p").string()); });
        CHECK(error.find(config_path) == 0);
        CHECK(error.find(v.expected) != std::string::npos);
        CHECK(error.find('\n') == std::string::npos);
    }
    json_write_file(config_path, original);
    CHECK_NOTHROW(network_load((dir / "p").string()));
}

// max |training logit - engine logit| over each row, relative to the row's largest logit. Both are
// float computations of the same sums in different orders (the engine's dot products and
// RMSNorm, sgemm blocks here): they differ by float rounding, ~1e-6 of the logits' scale through
// two layers; 1e-4 is the engine's own tolerance against numpy, and any convention mismatch
// (rotary pairing, KV-head mapping, norm placement) moves logits by O(1) of their scale.
void check_parity(const std::vector<float>& train, int64_t first_row, const std::vector<float>& engine, int64_t V) {
    const int64_t rows = static_cast<int64_t>(engine.size()) / V;
    for (int64_t r = 0; r < rows; ++r) {
        double err = 0, scale = 0;
        for (int64_t w = 0; w < V; ++w) {
            err = std::max(err, double(std::abs(train[(first_row + r) * V + w] - engine[r * V + w])));
            scale = std::max(scale, double(std::abs(train[(first_row + r) * V + w])));
        }
        CAPTURE(first_row + r);
        CHECK(scale > 1.0);
        CHECK(err <= 1e-4 * scale);
    }
}

TEST_CASE("policy checkpoint: the engine's logits on the saved folder equal the training forward's") {
    for (int64_t n_prefix : {0, 3}) {
        CAPTURE(n_prefix);
        test::TempDir dir;
        Network<float> net(small_config(n_prefix));
        randomise(net, 77 + n_prefix);
        SaveOptions options;
        options.tokenizer = tokenizer_path();
        network_save(net, (dir / "p").string(), options);

        // One sequence: BOS, the prefix slots, then 14 tokens.
        const std::vector<int64_t> words = {17, 300, 4, 4, 511, 90, 2, 123, 45, 6, 78, 9, 250, 3};
        Batch b;
        b.size = 1;
        b.length = 1 + n_prefix + static_cast<int64_t>(words.size());
        b.tokens = {1};
        b.tokens.insert(b.tokens.end(), n_prefix, -1);
        b.tokens.insert(b.tokens.end(), words.begin(), words.end());
        b.targets.assign(b.length, -1);
        const auto obs = test::random_values(n_prefix * 6, 5);
        b.observations.assign(obs.begin(), obs.end());
        net.forward(b);
        const std::vector<float> train = net.logits();
        const std::vector<float> prefix =
            n_prefix > 0 ? net.project(b.observations.data(), n_prefix) : std::vector<float>{};

        Checkpoint ck((dir / "p").string());
        Engine engine(ck, 1);
        std::vector<int64_t> ids = {1};
        ids.insert(ids.end(), words.begin(), words.end());
        // BOS's embedding, the projected prefix, then the embeddings of `tokens`.
        auto inputs = [&](const std::vector<int64_t>& tokens) {
            std::vector<float> rows = engine.embed({1});
            rows.insert(rows.end(), prefix.begin(), prefix.end());
            const std::vector<float> rest = engine.embed(tokens);
            rows.insert(rows.end(), rest.begin(), rest.end());
            return rows;
        };
        EngineState all = engine.new_state();
        check_parity(train, 0, engine.forward_embeddings(all, inputs(words), true), 512);

        // Prefill of BOS, prefix and 5 tokens, then one token at a time through the KV cache.
        EngineState step = engine.new_state();
        check_parity(train, 0, engine.forward_embeddings(step, inputs({words.begin(), words.begin() + 5}), true), 512);
        for (size_t i = 6; i < ids.size(); ++i)
            check_parity(train, n_prefix + static_cast<int64_t>(i), engine.forward(step, {ids[i]}, true), 512);
    }
}
