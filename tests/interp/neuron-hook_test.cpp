// A neuron set as the engine's hook: the set's neurons in their order, the mode, alpha and
// recording as asked, and a set that does not fit the checkpoint refused with its file named.
#include "interp/neuron-hook.h"

#include <doctest/doctest.h>

#include "helpers.h"
#include "interp/match.h"
#include "src/model/engine.h"
#include "src/model/ffn-hook.h"

using namespace interp;
using namespace interp::model;

namespace {

Neuron neuron(int64_t layer, int64_t index) {
    Neuron n;
    n.layer = layer;
    n.index = index;
    return n;
}

}  // namespace

TEST_CASE("neuron hook: a set that fits gives its neuron ids, in order, and a hook on them acts in the engine") {
    test::TempDir dir;
    test::synth(dir / "m", test::small_params());  // 2 layers of 64 neurons
    const Checkpoint ck((dir / "m").string());
    NeuronSet set;
    set.model = model_info(ck);
    set.neurons = {neuron(1, 17), neuron(0, 63)};
    set.considered = {neuron(0, 5)};  // considered but not in the set: not hooked

    const std::vector<NeuronId> ids = neuron_set_ids(set, "set.json", ck);
    CHECK(ids == std::vector<NeuronId>{{1, 17}, {0, 63}});
    const FfnHook hook = ffn_hook_make(ids, HookMode::replace, 3.5f, true);

    // The engine applies it: recorded activations, one per neuron, and different logits.
    Engine engine(ck, 1);
    EngineState plain = engine.new_state(), steered = engine.new_state();
    steered.hook = hook;
    const std::vector<int64_t> prompt = {1, 40, 41};
    const std::vector<float> a = engine.forward(plain, prompt), b = engine.forward(steered, prompt);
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
    CHECK(test::error_of([&] { neuron_set_ids(set, "s.json", ck); }) ==
          "s.json: neuron 1:64 does not exist in " + ck.dir() + " (2 layers of 64 neurons)");
    set.neurons = {neuron(2, 0)};
    CHECK(test::error_of([&] { neuron_set_ids(set, "s.json", ck); }) ==
          "s.json: neuron 2:0 does not exist in " + ck.dir() + " (2 layers of 64 neurons)");
    set.neurons = {neuron(0, 1)};
    set.model.fingerprint = "xxh3:0";
    CHECK(test::error_of([&] { neuron_set_ids(set, "s.json", ck); }) ==
          "s.json: made for another model (fingerprint xxh3:0; " + ck.dir() + " is " + ck.fingerprint() + "): interp match and filter make neurons of this one");
}
