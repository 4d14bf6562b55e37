// A tiny policy folder for the acting policy's tests, made the way the trainer makes the real one:
// a SentencePiece vocabulary trained here on the suites' instructions with the grammar's words as
// whole pieces, a seeded policy::Network<float> with an observation projector, and config.json's
// interp_policy keys (the observation layout, the grammar, the suites). Options leave out or spoil
// one thing at a time, for the bad-input cases.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "src/policy/network.h"
#include "src/vla/train.h"

namespace test {

struct TinyPolicyOptions {
    uint64_t seed = 1000;
    std::vector<std::string> suites = {"spatial", "object", "goal", "long"};  // the layout covers their scenes
    bool observation = true, grammar = true;  // write interp_policy.observation / .grammar
    bool projector_tensors = true;            // false: model.safetensors without projector.*
    std::string grammar_word;                 // not empty: the z slot's "up" renamed to this in config.json
};

// Writes the folder and returns the network it holds.
interp::policy::Network<float> tiny_policy_write(const std::filesystem::path& dir, const TinyPolicyOptions& options = {});

// A folder of the default options, written once per run for the cases that only read it.
const std::string& tiny_policy();

// A neuron set (interp.neuron_set/1) of `neurons` (layer, index) for the model in `model_dir`, or
// with `fingerprint` when it is given (a set made for another model).
void write_neuron_set(const std::string& path, const std::string& model_dir,
                      const std::vector<std::pair<int64_t, int64_t>>& neurons, const std::string& fingerprint = "");

// A training of minivla's layout at a tiny size (2 layers, d_model 32, d_ff 64) on the goal
// suite, one demonstration per task, 40 steps of 8 samples: a second or so.
interp::vla::TrainParams tiny_train_params(int threads);

}  // namespace test
