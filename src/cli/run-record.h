// What the interp executable tells the provenance record (src/core/provenance.h) about this run:
// the command line, the number of ranks, the libraries' versions, and, once the words are
// parsed, the subcommand's --threads.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace interp::cli {

void record_run(CLI::App& app, int argc, char** argv);

// "interp 0.1.0 (COMMIT, clean tree)", for --version.
std::string version_text();

}  // namespace interp::cli
