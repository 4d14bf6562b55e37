#include "src/model/engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <span>

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include "helpers.h"

using namespace interp;
using namespace interp::model;
using nlohmann::json;

namespace {

struct Reference {
    std::vector<double> logits;  // [T, V]
    std::vector<double> recorded;
};

// Runs tests/model/reference_forward.py on the request.
Reference reference(const test::fs::path& model, const json& request, const test::TempDir& dir) {
    const auto req = dir / "request.json", out = dir / "logits.f64";
    test::write_file(req, request.dump());
    auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/model/reference_forward.py") + " " +
                       test::quote(model.string()) + " " + test::quote(req.string()) + " " + test::quote(out.string()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
    Reference ref;
    const std::string bytes = test::read_file(out);
    ref.logits.resize(bytes.size() / 8);
    std::memcpy(ref.logits.data(), bytes.data(), bytes.size());
    ref.recorded = json::parse(r.out)["recorded"].get<std::vector<double>>();
    return ref;
}

// max |a - b| over a row, relative to max |b| of that row.
void check_rows(const std::vector<float>& got, const std::vector<double>& want, int64_t first_row, int64_t V) {
    const int64_t rows = static_cast<int64_t>(got.size()) / V;
    for (int64_t t = 0; t < rows; ++t) {
        double err = 0, scale = 0;
        for (int64_t w = 0; w < V; ++w) {
            err = std::max(err, std::abs(got[t * V + w] - want[(first_row + t) * V + w]));
            scale = std::max(scale, std::abs(want[(first_row + t) * V + w]));
        }
        CAPTURE(first_row + t);
        REQUIRE(err <= 1e-4 * scale);
    }
}

// Writes a checkpoint with the independent numpy writer (tests/model/write_checkpoint.py), the
// given fields merged into its LLaMA config.
void write_checkpoint(const test::fs::path& dir, const char* dtype, int shards, const char* layout, const json& fields) {
    const auto r = test::run(std::string(INTERP_PYTHON) + " " + test::quote(INTERP_TESTS_DIR "/model/write_checkpoint.py") +
                             " " + test::quote(dir.string()) + " " + dtype + " " + std::to_string(shards) + " " + layout +
                             " " + test::quote(fields.dump()));
    REQUIRE_MESSAGE(r.status == 0, r.err);
}

// The hook the parity cases run with (replace two neurons of layers 0 and 1, recording), and its
// form for reference_forward.py.
FfnHook parity_hook() { return {HookMode::replace, {{0, 5}, {1, 17}}, {2.5f, -1.5f}, true}; }
// The hook's neurons as reference_forward.py takes them: their layers and indices as two lists.
json hook_neurons_json(const FfnHook& hook) {
    json layers = json::array(), indices = json::array();
    for (const NeuronId& n : hook.neurons) layers.push_back(n.layer), indices.push_back(n.index);
    return {{"layers", layers}, {"neurons", indices}};
}
json hook_reference_json(const FfnHook& hook) {
    json j = hook_neurons_json(hook);
    j["mode"] = "replace";
    j["alpha"] = hook.alpha;
    return j;
}

}  // namespace

TEST_CASE("engine: logits match an independent numpy forward pass, prefill and KV-cache decoding, every hook mode") {
    struct Shape {
        int64_t d_model, heads, kv_heads;
        DType dtype;
        SynthLayout layout;
        bool tie;
    };
    const Shape shapes[] = {{32, 4, 4, DType::F32, SynthLayout::llama, false},
                            {64, 8, 2, DType::BF16, SynthLayout::openvla, false},
                            {48, 4, 1, DType::F16, SynthLayout::llama, true}};
    for (const auto& s : shapes) {
        CAPTURE(s.d_model);
        test::TempDir dir;
        SynthParams p = test::small_params();
        p.d_model = s.d_model;
        p.n_heads = s.heads;
        p.n_kv_heads = s.kv_heads;
        p.dtype = s.dtype;
        p.layout = s.layout;
        p.tie_embeddings = s.tie;
        p.plants = synth_parse_plants("up@1:17");
        test::synth(dir / "m", p);
        Checkpoint ck((dir / "m").string());
        Engine engine(ck, 2);
        const int64_t V = ck.lm_head().rows();
        const std::vector<int64_t> ids = {1, 17, 250, 3, 99, 511, 42};

        for (HookMode mode : {HookMode::none, HookMode::replace, HookMode::add, HookMode::scale}) {
            CAPTURE(static_cast<int>(mode));
            FfnHook hook;
            hook.mode = mode;
            hook.neurons = {{0, 5}, {1, 17}};
            hook.alpha = {mode == HookMode::scale ? 3.0f : 2.5f, mode == HookMode::scale ? -2.0f : 7.0f};
            hook.record = true;
            const char* names[] = {"none", "replace", "add", "scale"};
            json request = {{"ids", ids},
                            {"hook", hook_neurons_json(hook)}};
            request["hook"]["mode"] = names[static_cast<int>(mode)];
            request["hook"]["alpha"] = hook.alpha;

            // Prefill of the whole sequence.
            EngineState st = engine.new_state();
            st.hook = hook;
            const Reference ref = reference(dir / "m", request, dir);
            check_rows(engine.forward(st, ids), ref.logits, 0, V);
            REQUIRE(st.recorded.size() == 2);
            for (int n = 0; n < 2; ++n) CHECK(st.recorded[n] == doctest::Approx(ref.recorded[n]).epsilon(1e-4));

            // Three tokens, then one at a time through the KV cache.
            EngineState dec = engine.new_state();
            dec.hook = hook;
            check_rows(engine.forward(dec, {ids.begin(), ids.begin() + 3}), ref.logits, 0, V);
            for (size_t t = 3; t < ids.size(); ++t) check_rows(engine.forward(dec, {ids[t]}, false), ref.logits, t, V);
            for (int n = 0; n < 2; ++n) CHECK(dec.recorded[n] == doctest::Approx(ref.recorded[n]).epsilon(1e-4));
        }

        // A prompt of 80 positions, past the 64 from which attention runs as matrix products: whole,
        // and as 3 positions then 77 over the cached keys.
        std::vector<int64_t> long_ids;
        for (int64_t i = 0; i < 80; ++i) long_ids.push_back(1 + (i * 37 + 11) % 500);
        EngineState whole = engine.new_state();
        const Reference long_ref = reference(dir / "m", json{{"ids", long_ids}}, dir);
        check_rows(engine.forward(whole, long_ids), long_ref.logits, 0, V);
        EngineState chunks = engine.new_state();
        check_rows(engine.forward(chunks, {long_ids.begin(), long_ids.begin() + 3}), long_ref.logits, 0, V);
        check_rows(engine.forward(chunks, {long_ids.begin() + 3, long_ids.end()}), long_ref.logits, 3, V);
    }
}

TEST_CASE("engine: input embeddings (BOS, prefix vectors, tokens) match the numpy reference, in one chunk and in mixed "
          "chunk and KV-cache sequences, hook on every position") {
    // The policy's sequence: BOS, three observation vectors, instruction tokens and a separator,
    // then one word per call; the last call feeds a vector again. Each model runs it as one chunk
    // and as chunks of [BOS + prefix], [tokens], then single positions through the cache.
    struct Model {
        const char* what;
        std::function<void(const test::fs::path&)> write;
    };
    const std::vector<Model> models = {
        {"synth f32, 4 heads", [](const test::fs::path& m) { test::synth(m, test::small_params()); }},
        {"synth bf16 OpenVLA layout, 8 heads over 2 key/value heads",
         [](const test::fs::path& m) {
             SynthParams p = test::small_params();
             p.d_model = 64;
             p.n_heads = 8;
             p.n_kv_heads = 2;
             p.dtype = DType::BF16;
             p.layout = SynthLayout::openvla;
             test::synth(m, p);
         }},
        {"numpy writer, biases, gelu, rope_scaling dynamic past max_position_embeddings 6",
         [](const test::fs::path& m) {
             write_checkpoint(m, "bf16", 2, "openvla",
                              {{"head_dim", 8}, {"attention_bias", true}, {"mlp_bias", true}, {"hidden_act", "gelu"},
                               {"max_position_embeddings", 6}, {"rope_scaling", {{"rope_type", "dynamic"}, {"factor", 2.0}}}});
         }},
    };
    const std::vector<int64_t> instruction = {17, 50, 3, 9, 61};  // the separator last
    const std::vector<int64_t> words = {42, 5};
    const FfnHook hook = parity_hook();
    const json hook_json = hook_reference_json(hook);
    for (const Model& model : models) {
        const std::string what = model.what;
        CAPTURE(what);
        test::TempDir dir;
        model.write(dir / "m");
        Checkpoint ck((dir / "m").string());
        Engine engine(ck, 2);
        const int64_t V = ck.lm_head().rows(), d = ck.config().d_model;
        auto vector = [&](int k) {  // a prefix vector, larger than the embedding rows
            std::vector<float> v(d);
            for (int64_t i = 0; i < d; ++i) v[i] = 0.8f * std::sin(0.37f * float(i + 1) * float(k + 1) + float(k));
            return v;
        };
        // The whole sequence: as the reference's inputs, and as the engine's rows.
        json inputs = json::array({1});
        std::vector<float> rows = engine.embed({1});
        auto add_vector = [&](int k) {
            inputs.push_back(vector(k));
            const auto v = vector(k);
            rows.insert(rows.end(), v.begin(), v.end());
        };
        auto add_tokens = [&](const std::vector<int64_t>& ids) {
            for (int64_t id : ids) inputs.push_back(id);
            const auto e = engine.embed(ids);
            rows.insert(rows.end(), e.begin(), e.end());
        };
        for (int k = 0; k < 3; ++k) add_vector(k);
        add_tokens(instruction);
        add_tokens(words);
        add_vector(3);
        const int64_t T = static_cast<int64_t>(inputs.size()), prefix_rows = 4, tokens_end = prefix_rows + 5;
        REQUIRE(static_cast<int64_t>(rows.size()) == T * d);
        auto row_span = [&](int64_t begin, int64_t end) {
            return std::span<const float>(rows.data() + begin * d, static_cast<size_t>((end - begin) * d));
        };

        // One chunk.
        EngineState st = engine.new_state();
        st.hook = hook;
        const Reference one = reference(dir / "m", {{"inputs", inputs}, {"hook", hook_json}}, dir);
        const std::vector<float> logits = engine.forward_embeddings(st, rows);
        check_rows(logits, one.logits, 0, V);
        CHECK(st.position == T);
        for (int n = 0; n < 2; ++n) CHECK(st.recorded[n] == doctest::Approx(one.recorded[n]).epsilon(1e-4));

        // The hook acts on the prefix rows: without it their logits move by more than the tolerance.
        EngineState plain = engine.new_state();
        const std::vector<float> unhooked = engine.forward_embeddings(plain, row_span(0, prefix_rows));
        for (int64_t t = 1; t < prefix_rows; ++t) {
            double moved = 0;
            for (int64_t w = 0; w < V; ++w) moved = std::max(moved, double(std::abs(unhooked[t * V + w] - logits[t * V + w])));
            CHECK(moved > 1e-2);
        }

        // Chunks: [BOS + prefix] as embeddings, the instruction as ids, each word as an id through
        // the cache, the last vector as a one-row chunk.
        std::vector<int64_t> chunks = {prefix_rows, tokens_end - prefix_rows};
        chunks.resize(chunks.size() + T - tokens_end, 1);
        const Reference steps = reference(dir / "m", {{"inputs", inputs}, {"hook", hook_json}, {"chunks", chunks}}, dir);
        EngineState dec = engine.new_state();
        dec.hook = hook;
        check_rows(engine.forward_embeddings(dec, row_span(0, prefix_rows)), steps.logits, 0, V);
        check_rows(engine.forward(dec, instruction), steps.logits, prefix_rows, V);
        for (size_t w = 0; w < words.size(); ++w)
            check_rows(engine.forward(dec, {words[w]}, false), steps.logits, tokens_end + static_cast<int64_t>(w), V);
        check_rows(engine.forward_embeddings(dec, row_span(T - 1, T), false), steps.logits, T - 1, V);
        CHECK(dec.position == T);
        for (int n = 0; n < 2; ++n) CHECK(dec.recorded[n] == doctest::Approx(steps.recorded[n]).epsilon(1e-4));

        // A new sequence in the same state (position 0) reuses the cache memory and gives the same logits.
        dec.position = 0;
        CHECK(engine.forward_embeddings(dec, rows) == logits);
    }
}

TEST_CASE("engine: replacing a planted up neuron's activation raises the logit of up with alpha") {
    test::TempDir dir;
    SynthParams p = test::small_params();
    p.plants = synth_parse_plants("up@1:17");
    test::synth(dir / "m", p);
    Checkpoint ck((dir / "m").string());
    Engine engine(ck);
    const int64_t up = *ck.tokenizer().find_word("up"), V = ck.lm_head().rows();
    // The planted value vector is large (it gives `up` a logit of log V + 10 on its own), so the
    // residual stream is dominated by alpha * v from alpha ~ 1e-3 on and the final RMSNorm makes
    // the logit saturate: rising strictly below that, the argmax above it.
    auto up_logit = [&](float alpha, int64_t* argmax) {
        EngineState st = engine.new_state();
        st.hook = {HookMode::replace, {{1, 17}}, {alpha}, false};
        const auto logits = engine.forward(st, {1, 40, 41, 42}, false);
        REQUIRE(static_cast<int64_t>(logits.size()) == V);
        if (argmax) *argmax = std::max_element(logits.begin(), logits.end()) - logits.begin();
        return logits[up];
    };
    double previous = -INFINITY;
    for (float alpha : {0.0f, 1e-4f, 3e-4f, 1e-3f, 3e-3f, 1e-2f, 3e-2f}) {
        CAPTURE(alpha);
        const double logit = up_logit(alpha, nullptr);
        CHECK(logit > previous);
        previous = logit;
    }
    int64_t argmax = -1;
    CHECK(up_logit(20.0f, &argmax) >= previous - 1e-4);
    CHECK(argmax == up);
}

TEST_CASE("engine: bad input is refused with a clear error") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    Checkpoint ck((dir / "m").string());
    Engine engine(ck);
    EngineState st = engine.new_state();
    CHECK(test::error_of([&] { engine.forward(st, {1, 512}); }) == "forward: token id 512 outside the vocabulary [0, 512)");
    CHECK(test::error_of([&] { engine.forward(st, {}); }) == "forward: nothing to run (no positions)");
    CHECK(test::error_of([&] { engine.embed({3, -1}); }) == "forward: token id -1 outside the vocabulary [0, 512)");
    CHECK(test::error_of([&] { engine.forward_embeddings(st, std::vector<float>(40)); }) ==
          "forward: 40 input embedding values are not whole rows of d_model = 32");
    st.hook = {HookMode::replace, {{2, 0}}, {1.0f}, false};
    CHECK(test::error_of([&] { engine.forward(st, {1}); }).find("hook neuron 2:0 does not exist") != std::string::npos);
    st.hook = {};
    st.position = 2047;
    CHECK(test::error_of([&] { engine.forward(st, {1, 2}); }).find("2049 positions exceed max_position_embeddings = 2048") !=
          std::string::npos);
}

TEST_CASE("engine: every forward-pass field transformers honours matches the numpy reference, prefill and KV-cache steps, hook on") {
    // The numpy writer's model: 2 layers, d_model 16, d_ff 24, 4 heads, 2 key/value heads, 70 rows.
    // rope_theta 100 with head_dim 8 gives wavelengths of 6, 20, 63 and 199 positions, so that
    // llama3's bands (original 64: kept below 16, divided by 8 above 64) all have members.
    const json llama3 = {{"rope_type", "llama3"}, {"factor", 8.0}, {"low_freq_factor", 1.0},
                         {"high_freq_factor", 4.0}, {"original_max_position_embeddings", 64}};
    json llama3_parameters = llama3;
    llama3_parameters["rope_theta"] = 100.0;
    struct Variant {
        const char* what;
        json fields;
        const char* dtype = "f32";
        int shards = 1;
        const char* layout = "llama";
    };
    const std::vector<Variant> variants = {
        {"head_dim 8, not hidden_size / heads", {{"head_dim", 8}}},
        {"attention_bias", {{"attention_bias", true}}},
        {"mlp_bias", {{"mlp_bias", true}}},
        {"hidden_act gelu", {{"hidden_act", "gelu"}}},
        {"hidden_act gelu_pytorch_tanh", {{"hidden_act", "gelu_pytorch_tanh"}}},
        {"hidden_act relu", {{"hidden_act", "relu"}}},
        {"rope_scaling linear ('type' spelling)",
         {{"head_dim", 8}, {"rope_theta", 100.0}, {"rope_scaling", {{"type", "linear"}, {"factor", 4.0}}}}},
        {"rope_scaling llama3", {{"head_dim", 8}, {"rope_theta", 100.0}, {"rope_scaling", llama3}}},
        {"rope_parameters llama3 (transformers 5)",
         {{"head_dim", 8}, {"rope_parameters", llama3_parameters}}},
        {"rope_scaling dynamic, past max_position_embeddings 6",
         {{"head_dim", 8}, {"max_position_embeddings", 6}, {"rope_scaling", {{"rope_type", "dynamic"}, {"factor", 2.0}}}}},
        {"everything at once, bf16 in two OpenVLA shards",
         {{"head_dim", 8}, {"rope_theta", 100.0}, {"rope_scaling", llama3}, {"attention_bias", true}, {"mlp_bias", true},
          {"hidden_act", "gelu"}},
         "bf16", 2, "openvla"},
    };
    const std::vector<int64_t> ids = {1, 17, 50, 3, 9, 61, 42, 5, 33, 68, 20, 11};
    const FfnHook hook = parity_hook();
    const json hook_json = hook_reference_json(hook);
    for (const Variant& variant : variants) {
        const std::string what = variant.what;
        CAPTURE(what);
        test::TempDir dir;
        write_checkpoint(dir / "m", variant.dtype, variant.shards, variant.layout, variant.fields);
        Checkpoint ck((dir / "m").string());
        REQUIRE(ck.forward_refusal().empty());
        Engine engine(ck, 2);
        const int64_t V = ck.lm_head().rows();

        // Prefill of the whole sequence in one call.
        EngineState st = engine.new_state();
        st.hook = hook;
        const Reference ref = reference(dir / "m", {{"ids", ids}, {"hook", hook_json}}, dir);
        check_rows(engine.forward(st, ids), ref.logits, 0, V);
        for (int n = 0; n < 2; ++n) CHECK(st.recorded[n] == doctest::Approx(ref.recorded[n]).epsilon(1e-4));

        // Three tokens, then one per call through the KV cache (for dynamic RoPE, each call past
        // max_position_embeddings turns with new frequencies; the reference is told the calls).
        std::vector<int64_t> chunks = {3};
        chunks.resize(ids.size() - 2, 1);
        const Reference steps = reference(dir / "m", {{"ids", ids}, {"hook", hook_json}, {"chunks", chunks}}, dir);
        EngineState dec = engine.new_state();
        dec.hook = hook;
        check_rows(engine.forward(dec, {ids.begin(), ids.begin() + 3}), steps.logits, 0, V);
        for (size_t t = 3; t < ids.size(); ++t) check_rows(engine.forward(dec, {ids[t]}, false), steps.logits, t, V);
        for (int n = 0; n < 2; ++n) CHECK(dec.recorded[n] == doctest::Approx(steps.recorded[n]).epsilon(1e-4));
    }
}

TEST_CASE("engine: a model the forward pass does not compute is refused when the engine is made") {
    test::TempDir dir;
    write_checkpoint(dir / "m", "f32", 1, "llama", {{"rope_scaling", {{"rope_type", "yarn"}, {"factor", 4.0}}}});
    Checkpoint ck((dir / "m").string());  // opens: the projection weights are as usual
    const std::string expected = (dir / "m" / "config.json").string() +
                                 ": rope_scaling: rope_type \"yarn\" is not computed by interp's forward pass (default, "
                                 "linear, dynamic and llama3 are)";
    CHECK(ck.forward_refusal() == expected);
    CHECK(test::error_of([&] { Engine engine(ck); }) == expected);
}

TEST_CASE("engine: a bf16 prompt's logits are the same bits on 1, 2 and 3 threads, with weights wider than a product's slice") {
    // d_ff 1536 and lm_head's 1024 rows span several of linear's 512-row slices.
    SynthParams p = test::small_params();
    p.d_model = 256;
    p.d_ff = 1536;
    p.vocab = 1024;
    p.dtype = DType::BF16;
    test::TempDir dir;
    test::synth(dir / "m", p);
    const Checkpoint ck((dir / "m").string());
    std::vector<int64_t> ids;
    for (int64_t i = 0; i < 24; ++i) ids.push_back(1 + (i * 37) % 1000);
    const auto logits = [&](int threads) {
        const Engine engine(ck, threads);
        EngineState state = engine.new_state();
        return engine.forward(state, ids);
    };
    const std::vector<float> one = logits(1);
    for (const int threads : {2, 3}) {
        CAPTURE(threads);
        const std::vector<float> other = logits(threads);
        REQUIRE(other.size() == one.size());
        CHECK(std::memcmp(other.data(), one.data(), one.size() * sizeof(float)) == 0);
    }
}
