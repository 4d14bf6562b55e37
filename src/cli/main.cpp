// The interp executable: one subcommand per pipeline stage (DESIGN.md). Errors reach the user as
// a single line on stderr and a non-zero exit status: 1 for bad input, 2 for bad usage.
#include <cstdio>
#include <exception>

#include "cli/commands.h"
#include "core/error.h"

int main(int argc, char** argv) {
    CLI::App app{"interp: find, curate and validate concept neurons in LLaMA-family models (OpenVLA, LLaMA-2)"};
    app.name("interp");
    app.set_version_flag("--version", "interp 0.1.0");
    app.require_subcommand(1);
    interp::cli::add_inspect_command(app);
    interp::cli::add_synth_command(app);
    interp::cli::add_project_command(app);
    interp::cli::add_match_command(app);
    interp::cli::add_filter_command(app);
    interp::cli::add_index_command(app);
    interp::cli::add_forward_command(app);
    interp::cli::add_report_command(app);
    interp::cli::add_sim_command(app);
    interp::cli::add_train_policy_command(app);
    interp::cli::add_eval_command(app);
    interp::cli::add_train_rl_command(app);
    interp::cli::add_ui_command(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;  // --help and --version exit 0, every usage error 2
    } catch (const interp::Error& e) {
        std::fprintf(stderr, "interp: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "interp: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
