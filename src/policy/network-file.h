// The policy network as a Hugging Face checkpoint folder, the layout every interp command reads:
// config.json with the LLaMA fields (model_type "llama", untied embeddings, float32), one
// model.safetensors holding the LLaMA tensors under their HF names and the observation projector
// under projector.* (OpenVLA keeps its projector beside the LLaMA tensors the same way, so
// `interp inspect` counts it among the other tensors), and optionally the tokenizer.model the
// vocabulary came from. The projector's shape lives in config.json under "interp_policy", next
// to whatever else the caller records there (observation layout, action grammar).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "src/policy/network.h"

namespace interp::policy {

struct SaveOptions {
    std::string tokenizer;          // a tokenizer.model to copy into the folder; empty: none
    nlohmann::ordered_json policy;  // more keys for config.json's "interp_policy" object
    bool replace = false;           // replace an existing non-empty folder
};

// Writes the folder atomically (built beside `dir`, renamed into place) and opens the result as a
// model::Checkpoint before committing it, so what appears is what the engine can read. Throws
// Error for an existing non-empty folder without `replace`, an unreadable tokenizer, or a
// "policy" object that tries to set the projector's keys.
void network_save(const Network<float>& network, const std::string& dir, const SaveOptions& options = {});

// Reads a folder network_save wrote; throws Error naming the file and the tensor or field at
// fault (a missing projector tensor, a shape config.json does not imply, a dtype other than F32).
Network<float> network_load(const std::string& dir);

// The "interp_policy" object of a folder's config.json (empty when absent).
nlohmann::json network_policy_config(const std::string& dir);

}  // namespace interp::policy
