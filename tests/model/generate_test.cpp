// The top tokens of a row of logits, and greedy decoding through the engine's KV cache.
#include <doctest/doctest.h>

#include <cmath>

#include "model/planted-up.h"
#include "src/model/ffn-hook.h"
#include "src/model/generate.h"

using namespace interp;
using namespace interp::model;

TEST_CASE("generate: logits_top orders the highest logits, ties to the lower id, with softmax probabilities") {
    const std::vector<float> logits = {1, 3, 3, -1, 2};
    double z = 0;
    for (float l : logits) z += std::exp(double(l));
    const auto top = logits_top(logits.data(), 5, 3);
    REQUIRE(top.size() == 3);
    CHECK(top[0].id == 1);
    CHECK(top[1].id == 2);
    CHECK(top[2].id == 4);
    CHECK(top[0].probability == doctest::Approx(std::exp(3.0) / z));
    CHECK(top[2].probability == doctest::Approx(std::exp(2.0) / z));
    const auto all = logits_top(logits.data(), 5, 10);
    REQUIRE(all.size() == 5);
    CHECK(all.back().id == 3);
    double sum = 0;
    for (const auto& t : all) sum += t.probability;
    CHECK(sum == doctest::Approx(1.0));
    // Large logits do not overflow.
    const std::vector<float> large = {1000, 999};
    CHECK(logits_top(large.data(), 2, 1)[0].probability == doctest::Approx(1 / (1 + std::exp(-1.0))));
}

TEST_CASE("generate: greedy tokens are those a fresh forward pass over the whole sequence ranks first, and the hook steers them") {
    const test::PlantedUp model;
    const Engine& engine = model.engine;
    const int64_t up = model.up, V = model.vocab;
    const std::vector<int64_t> prompt = {1, 40, 41};

    auto greedy = [&](const FfnHook& hook, int count) {
        EngineState st = engine.new_state();
        st.hook = hook;
        const std::vector<float> logits = engine.forward(st, prompt, false);
        const std::vector<int64_t> tokens = generate_greedy(engine, st, logits, count);
        CHECK(st.position == static_cast<int64_t>(prompt.size()) + count);
        return tokens;
    };
    const std::vector<int64_t> tokens = greedy({}, 6);
    REQUIRE(tokens.size() == 6);
    std::vector<int64_t> sequence = prompt;
    for (int64_t token : tokens) {
        EngineState fresh = engine.new_state();
        const std::vector<float> all = engine.forward(fresh, sequence);  // no KV cache reuse
        CHECK(logits_top(all.data() + all.size() - V, V, 1)[0].id == token);
        sequence.push_back(token);
    }
    CHECK(greedy({}, 0).empty());

    // With the planted up neuron replaced by a large alpha at every position, every token is up.
    const std::vector<int64_t> steered = greedy(ffn_hook_make({{1, 17}}, HookMode::replace, 20.0f), 4);
    CHECK(steered == std::vector<int64_t>(4, up));
    CHECK(tokens != steered);
}
