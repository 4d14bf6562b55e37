#include "src/model/checkpoint.h"

#include <algorithm>
#include <cmath>

#include <doctest/doctest.h>

#include "helpers.h"
#include "src/core/json-file.h"

using namespace interp;
using namespace interp::model;

namespace {

// Argmax over the vocabulary of lm_head · (value vector of neuron (layer, index)): the reference
// vocabulary projection, one neuron at a time, in double precision.
int64_t top_token(const Checkpoint& ck, int64_t layer, int64_t index) {
    const auto& down = ck.layer(layer, LayerWeight::down_proj);
    std::vector<float> v(down.rows()), row(ck.config().d_model);
    down.column_to_f32(index, v.data());
    int64_t best = -1;
    double best_logit = -INFINITY;
    for (int64_t w = 0; w < ck.lm_head().rows(); ++w) {
        ck.lm_head().row_to_f32(w, row.data());
        double z = 0;
        for (size_t k = 0; k < v.size(); ++k) z += double(row[k]) * v[k];
        if (z > best_logit) best_logit = z, best = w;
    }
    return best;
}

}  // namespace

TEST_CASE("checkpoint: a plain f32 synthetic checkpoint, planted neurons rank their token first") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.plants = synth_parse_plants("up@1:17,down@0:3,left@1:0");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    CHECK(ck.prefix().empty());
    CHECK_FALSE(ck.config().nested);
    CHECK_FALSE(ck.sharded());
    CHECK_FALSE(ck.lm_head_tied());
    CHECK(ck.dtype() == DType::F32);
    CHECK(ck.shards().size() == 1);
    CHECK(ck.required_tensors() == 2 * 9 + 3);
    CHECK(ck.other_tensors() == 0);
    CHECK(ck.layer(1, LayerWeight::down_proj).shape == std::vector<int64_t>{32, 64});
    CHECK(ck.layer(0, LayerWeight::k_proj).shape == std::vector<int64_t>{32, 32});
    const uint64_t expected_params = 2ull * 512 * 32 + 32 + 2 * (2 * 32 + 4 * 32 * 32 + 3 * 32 * 64);
    CHECK(ck.parameter_count() == expected_params);
    const Tokenizer& tok = ck.tokenizer();
    CHECK(top_token(ck, 1, 17) == *tok.find_word("up"));
    CHECK(top_token(ck, 0, 3) == *tok.find_word("down"));
    CHECK(top_token(ck, 1, 0) == *tok.find_word("left"));
    CHECK(top_token(ck, 1, 18) != *tok.find_word("up"));  // an unplanted neighbour
    const auto synthetic = ck.config().raw["interp_synthetic"];
    CHECK(synthetic["plants"][0]["flat"] == 1 * 64 + 17);
}

TEST_CASE("checkpoint: OpenVLA layout, bf16, three shards, padded vocabulary") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.layout = SynthLayout::openvla;
    p.dtype = DType::BF16;
    p.shards = 3;
    p.plants = synth_parse_plants("forward@1:5");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    CHECK(ck.prefix() == "language_model.");
    CHECK(ck.config().nested);
    CHECK(ck.config().architecture == "OpenVLAForActionPrediction");
    CHECK(ck.sharded());
    CHECK(ck.shards().size() == 3);
    CHECK(ck.config().vocab_size == 576);  // 512 pieces + <PAD>, padded to a multiple of 64
    CHECK(ck.tokenizer().size() == 512);
    CHECK(ck.embed_tokens().rows() == 576);
    CHECK(ck.dtype() == DType::BF16);
    CHECK(ck.other_tensors() == 109);  // the two towers and the projector (cli/inspect_test.cpp counts them)
    const std::vector<std::string> others = ck.other_tensor_names();
    CHECK(static_cast<int64_t>(others.size()) == ck.other_tensors());
    CHECK(std::is_sorted(others.begin(), others.end()));
    CHECK(ck.other_tensor("projector.fc3.bias").has_value());
    CHECK(ck.other_tensor("projector.fc3.bias")->shape == std::vector<int64_t>{32});
    CHECK_FALSE(ck.other_tensor("language_model.model.norm.weight").has_value());  // the LLaMA part's own
    CHECK_FALSE(ck.other_tensor("projector.fc4.weight").has_value());
    CHECK(ck.layer(0, LayerWeight::up_proj).name == "language_model.model.layers.0.mlp.up_proj.weight");
    CHECK(top_token(ck, 1, 5) == *ck.tokenizer().find_word("forward"));
}

TEST_CASE("checkpoint: tied embeddings and grouped-query attention in f16") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.tie_embeddings = true;
    p.n_heads = 8;
    p.n_kv_heads = 2;
    p.dtype = DType::F16;
    p.plants = synth_parse_plants("right@0:9");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    CHECK(ck.lm_head_tied());
    CHECK(ck.lm_head().data == ck.embed_tokens().data);
    CHECK(ck.config().n_kv_heads == 2);
    CHECK(ck.layer(0, LayerWeight::k_proj).shape == std::vector<int64_t>{8, 32});
    CHECK(top_token(ck, 0, 9) == *ck.tokenizer().find_word("right"));
}

TEST_CASE("checkpoint: the fingerprint follows the weights, not the sharding") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    test::synth(dir / "a", p);
    test::synth(dir / "b", p);
    p.shards = 2;
    test::synth(dir / "c", p);
    p.shards = 1;
    p.seed = 99;
    test::synth(dir / "d", p);
    const std::string a = Checkpoint((dir / "a").string()).fingerprint();
    CHECK(a.rfind("xxh3:", 0) == 0);
    CHECK(a.size() == 5 + 16);
    CHECK(Checkpoint((dir / "b").string()).fingerprint() == a);
    CHECK(Checkpoint((dir / "c").string()).fingerprint() == a);
    CHECK(Checkpoint((dir / "d").string()).fingerprint() != a);
}

TEST_CASE("checkpoint: files from an independent numpy writer read back exactly") {
    for (const char* variant : {"f32 1 llama", "bf16 2 openvla", "f16 1 llama", "bf16 1 llama",
                                "bf16 2 openvla '{\"attention_bias\": true, \"mlp_bias\": true, \"head_dim\": 8}'"}) {
        const std::string args = variant;
        CAPTURE(args);
        test::TempDir dir;
        const auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/model/write_checkpoint.py") +
                                 " " + test::quote((dir / "m").string()) + " " + variant);
        REQUIRE_MESSAGE(r.status == 0, r.err);
        Checkpoint ck((dir / "m").string());
        const auto expected = json_read_file((dir / "m" / "expected.json").string());
        CHECK(ck.config().n_kv_heads == 2);
        CHECK(ck.required_tensors() == static_cast<int64_t>(expected.size()));
        auto check_view = [&](const WeightView& w) {
            CAPTURE(w.name);
            const auto& e = expected.at(w.name);
            CHECK(e["shape"].get<std::vector<int64_t>>() == w.shape);
            std::vector<float> row(w.cols());
            w.row_to_f32(0, row.data());
            const auto first = e["first_row"].get<std::vector<double>>();
            REQUIRE(first.size() == (w.shape.size() == 2 ? row.size() : size_t(w.rows())));
            if (w.shape.size() == 1) {
                row.resize(w.rows());
                convert_to_f32(w.dtype, w.data, row.data(), w.rows());
            }
            for (size_t i = 0; i < first.size(); ++i) CHECK(row[i] == static_cast<float>(first[i]));
        };
        check_view(ck.embed_tokens());
        check_view(ck.lm_head());
        check_view(ck.final_norm());
        for (int64_t l = 0; l < 2; ++l)
            for (auto w : {LayerWeight::attn_norm, LayerWeight::q_proj, LayerWeight::k_proj, LayerWeight::down_proj})
                check_view(ck.layer(l, w));
        const bool biased = ck.config().attention_bias;
        CHECK(ck.config().mlp_bias == biased);
        CHECK(ck.forward_refusal().empty());
        for (int64_t l = 0; l < 2; ++l)
            for (auto w : {LayerWeight::q_proj, LayerWeight::k_proj, LayerWeight::v_proj, LayerWeight::o_proj,
                           LayerWeight::gate_proj, LayerWeight::up_proj, LayerWeight::down_proj}) {
                const WeightView* bias = ck.layer_bias(l, w);
                REQUIRE((bias != nullptr) == biased);
                if (!bias) continue;
                CHECK(bias->shape == std::vector<int64_t>{ck.layer(l, w).rows()});
                check_view(*bias);
            }
        CHECK(ck.layer_bias(0, LayerWeight::attn_norm) == nullptr);
    }
}
