// Each subcommand lives in its own file and registers itself on the application here.
// Subcommands throw interp::Error for bad input; main() prints it as one line and exits 1.
#pragma once

#include <CLI/CLI.hpp>

namespace interp::cli {

void add_inspect_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_project_command(CLI::App& app);
void add_match_command(CLI::App& app);
void add_filter_command(CLI::App& app);  // and `set`
void add_index_command(CLI::App& app);
void add_forward_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_sim_command(CLI::App& app);
void add_train_policy_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_train_rl_command(CLI::App& app);
void add_tune_pid_command(CLI::App& app);
void add_ui_command(CLI::App& app);
void add_reproduce_command(CLI::App& app);
void add_attribute_command(CLI::App& app);
void add_evidence_command(CLI::App& app);
void add_convert_command(CLI::App& app);  // and export-cvector
void add_export_cvector_command(CLI::App& app);

}  // namespace interp::cli
