// The options every command that runs an OpenVLA checkpoint takes (vla::OpenVlaOptions), defined
// once: --unnorm-key, --center-crop and --activations.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "src/vla/policy-model.h"

namespace interp::cli {

// Adds the three options to `cmd`, writing into `o`; `when` begins each one's help ("With
// --image", "With an OpenVLA --policy"). Returns them, for a caller that ties them to another
// option (CLI::Option::needs).
std::vector<CLI::Option*> add_openvla_options(CLI::App* cmd, vla::OpenVlaOptions& o, const std::string& when);

// Whether any of them differs from its default (the embedded policy refuses them).
bool openvla_options_given(const vla::OpenVlaOptions& o);

}  // namespace interp::cli
