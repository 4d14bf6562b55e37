// The interp executable: one subcommand per pipeline stage (docs/DESIGN.md, "Pipeline"). Errors reach the user as
// a single line on stderr and a non-zero exit status: 1 for bad input, 2 for bad usage. Under
// mpirun or srun the same binary runs as one of N ranks (src/dist/cluster.h): the subcommands
// that split their work do so, the others refuse to run as more than one process.
#include <cstdio>
#include <exception>
#include <set>
#include <string>

#include "src/cli/commands.h"
#include "src/cli/run-record.h"
#include "src/core/error.h"
#include "src/dist/cluster.h"

namespace {

// The subcommands (and subcommand paths) whose work splits over ranks.
bool distributed(int argc, char** argv) {
    static const std::set<std::string> split = {"project", "index build", "sim", "eval", "train-rl", "evidence"};
    std::string path;
    for (int i = 1; i < argc && argv[i][0] != '-'; ++i) {
        path += (path.empty() ? "" : " ") + std::string(argv[i]);
        if (split.count(path)) return true;
    }
    return argc < 2 || argv[1][0] == '-';  // --help, --version
}

int run(int argc, char** argv) {
    CLI::App app{"interp: find, curate and validate concept neurons in LLaMA-family models (OpenVLA, LLaMA-2)"};
    app.name("interp");
    app.set_version_flag("--version", interp::cli::version_text());
    app.require_subcommand(1);
    // A usage error is one line too, naming the subcommand whose --help lists the options. Set before
    // the subcommands are added: each takes its parent's.
    app.failure_message([](const CLI::App* root, const CLI::Error& e) {
        std::string path = root->get_name();
        for (const CLI::App* at = root; !at->get_subcommands().empty();) {
            at = at->get_subcommands().front();
            path += " " + at->get_name();
        }
        return interp::cat(path, ": ", e.what(), " (", path, " --help lists the options)\n");
    });
    app.footer("\nUnder mpirun or srun, project, index build, sim, eval, evidence and train-rl --task each split their work over the\n"
               "ranks, and rank 0 writes what one process would (README, \"Scale-out\").");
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
    interp::cli::add_tune_pid_command(app);
    interp::cli::add_ui_command(app);
    interp::cli::add_reproduce_command(app);
    interp::cli::add_attribute_command(app);
    interp::cli::add_evidence_command(app);
    interp::cli::add_convert_command(app);
    interp::cli::add_export_cvector_command(app);
    interp::cli::record_run(app, argc, argv);
    const bool root = interp::dist::is_root();
    try {
        if (interp::dist::ranks() > 1 && !distributed(argc, argv))
            interp::dist::collective([&] {
                interp::fail("'", argc > 1 ? argv[1] : "", "' runs as one process: start it without mpirun or srun "
                             "(project, index build, sim, eval, evidence and train-rl split over ranks)");
            });
        app.parse(argc, argv);
    } catch (const interp::dist::Reported& e) {
        return e.status;  // rank 0 has said what went wrong
    } catch (const CLI::ParseError& e) {
        if (!root) return interp::dist::status_of(std::current_exception());  // every rank parsed the same words; rank 0 prints them
        return app.exit(e) == 0 ? 0 : 2;  // --help and --version exit 0, every usage error 2
    } catch (const std::exception& e) {
        const bool ours = dynamic_cast<const interp::Error*>(&e) != nullptr;
        if (interp::dist::ranks() == 1 || root) {
            std::fprintf(stderr, ours ? "interp: %s\n" : "interp: error: %s\n", e.what());
            return 1;
        }
        // An error outside the collective steps: the other ranks cannot learn of it, so all stop.
        std::fprintf(stderr, "interp: rank %d: %s\n", interp::dist::rank(), e.what());
        interp::dist::abort_all(1);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    interp::dist::init(&argc, &argv);
    return interp::dist::finish(run(argc, argv));
}
