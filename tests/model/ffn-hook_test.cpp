// The hook builder: the hook it makes for a list of neurons, and that the engine acts with it.
#include <doctest/doctest.h>

#include "model/planted-up.h"
#include "src/model/ffn-hook.h"
#include "src/model/generate.h"

using namespace interp;
using namespace interp::model;

TEST_CASE("ffn hook: mode names, and a hook for a list of neurons with one alpha each") {
    for (HookMode m : {HookMode::replace, HookMode::add, HookMode::scale}) CHECK(hook_mode_from_name(hook_mode_name(m)) == m);
    CHECK_FALSE(hook_mode_from_name("none").has_value());
    CHECK_FALSE(hook_mode_from_name("Replace").has_value());
    const FfnHook hook = ffn_hook_make({{1, 17}, {0, 3}, {1, 2}}, HookMode::add, 2.5f, true);
    CHECK(hook.mode == HookMode::add);
    CHECK(hook.neurons == std::vector<NeuronId>{{1, 17}, {0, 3}, {1, 2}});
    CHECK(hook.alpha == std::vector<float>{2.5f, 2.5f, 2.5f});
    CHECK(hook.record);
    CHECK(ffn_hook_make({}, HookMode::replace, 1.0f).neurons.empty());
}

TEST_CASE("ffn hook: the engine replaces, adds to or scales the set's activations and records them before") {
    const test::PlantedUp model;
    const Engine& engine = model.engine;
    const int64_t up = model.up, V = model.vocab;
    const std::vector<int64_t> prompt = {1, 40, 41, 42};
    auto run = [&](const FfnHook& hook, std::vector<float>* recorded = nullptr) {
        EngineState st = engine.new_state();
        st.hook = hook;
        std::vector<float> logits = engine.forward(st, prompt, false);
        if (recorded) *recorded = st.recorded;
        return logits;
    };
    std::vector<float> m;  // the planted neuron's own activation at the last position
    const std::vector<float> plain = run(ffn_hook_make({{1, 17}}, HookMode::scale, 1.0f, true), &m);
    REQUIRE(m.size() == 1);
    CHECK(m[0] != 0.0f);
    // Replacing it with 0 silences it, with a large alpha makes `up` the most likely next token;
    // adding (alpha - m) gives the same activation, so the same logits; scaling by alpha / m too.
    const std::vector<float> silenced = run(ffn_hook_make({{1, 17}}, HookMode::replace, 0.0f));
    CHECK(logits_top(silenced.data(), V, 1)[0].id != up);
    CHECK(silenced[up] < plain[up]);
    const float alpha = 20.0f;
    const std::vector<float> replaced = run(ffn_hook_make({{1, 17}}, HookMode::replace, alpha));
    CHECK(logits_top(replaced.data(), V, 1)[0].id == up);
    const std::vector<float> added = run(ffn_hook_make({{1, 17}}, HookMode::add, alpha - m[0]));
    const std::vector<float> scaled = run(ffn_hook_make({{1, 17}}, HookMode::scale, alpha / m[0]));
    for (int64_t i = 0; i < V; ++i) {
        CHECK(added[i] == doctest::Approx(replaced[i]).epsilon(1e-4));
        CHECK(scaled[i] == doctest::Approx(replaced[i]).epsilon(1e-4));
    }
    // Neurons the model lacks are refused when the hook is used.
    CHECK(test::error_of([&] { run(ffn_hook_make({{2, 0}}, HookMode::replace, 1.0f)); }).find("hook neuron 2:0 does not exist") !=
          std::string::npos);
}
