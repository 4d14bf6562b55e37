// A neuron set as the engine's hook: the set's neurons in their order, the mode, alpha and
// recording as asked, and a set that does not fit the checkpoint refused with its file named.
#include "interp/neuron-hook.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "interp/match.h"
#include "model/engine.h"

using namespace interp;

namespace {

Neuron neuron(int64_t layer, int64_t index) {
    Neuron n;
    n.layer = layer;
    n.index = index;
    return n;
}

}  // namespace

TEST_CASE("neuron hook: a set that fits becomes a hook on its neurons that the engine applies") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());  // 2 layers of 64 neurons
    const Checkpoint ck((dir / "m").string());
    NeuronSet set;
    set.model = model_info(ck);
    set.neurons = {neuron(1, 17), neuron(0, 63)};
    set.considered = {neuron(0, 5)};  // considered but not in the set: not hooked

    const FfnHook hook = ffn_hook_from_set(set, "set.json", ck, HookMode::replace, 3.5f, true);
    CHECK(hook.mode == HookMode::replace);
    CHECK(hook.layers == std::vector<int64_t>{1, 0});
    CHECK(hook.neurons == std::vector<int64_t>{17, 63});
    CHECK(hook.alpha == std::vector<float>{3.5f, 3.5f});
    CHECK(hook.record);
    CHECK_FALSE(ffn_hook_from_set(set, "set.json", ck, HookMode::add, 0).record);

    // The engine applies it: recorded activations, one per neuron, and different logits.
    Engine engine(ck, 1);
    EngineState plain = engine.new_state(), steered = engine.new_state();
    steered.hook = hook;
    const std::vector<int64_t> ids = {1, 40, 41};
    const std::vector<float> a = engine.forward(plain, ids), b = engine.forward(steered, ids);
    CHECK(steered.recorded.size() == 2);
    CHECK(a != b);
}

TEST_CASE("neuron hook: a set for another model or with a neuron the model lacks is one error naming the file") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());
    const Checkpoint ck((dir / "m").string());
    NeuronSet set;
    set.model = model_info(ck);
    set.neurons = {neuron(1, 64)};
    CHECK(test::error_of([&] { ffn_hook_from_set(set, "s.json", ck, HookMode::replace, 1); }) ==
          "s.json: neuron 1:64 does not exist in " + ck.dir() + " (2 layers of 64 neurons)");
    set.neurons = {neuron(2, 0)};
    CHECK(test::error_of([&] { ffn_hook_from_set(set, "s.json", ck, HookMode::replace, 1); }) ==
          "s.json: neuron 2:0 does not exist in " + ck.dir() + " (2 layers of 64 neurons)");
    set.neurons = {neuron(0, 1)};
    set.model.fingerprint = "xxh3:0";
    CHECK(test::error_of([&] { ffn_hook_from_set(set, "s.json", ck, HookMode::replace, 1); }) ==
          "s.json: made for another model (fingerprint xxh3:0; " + ck.dir() + " is " + ck.fingerprint() + ")");
}
