#include "src/cli/run-record.h"

#include <cblas.h>
#include <cstdlib>

#include <Eigen/Core>
#include <mujoco/mujoco.h>

#include "src/core/provenance.h"
#include "src/core/threads.h"
#include "src/dist/cluster.h"

#ifndef INTERP_SENTENCEPIECE_VERSION
#define INTERP_SENTENCEPIECE_VERSION "unknown"
#endif
#ifndef INTERP_HNSWLIB_VERSION
#define INTERP_HNSWLIB_VERSION "unknown"
#endif

namespace interp::cli {

namespace {

// The --threads of the subcommand (or subcommand path, "index build") that was given, 0 (every
// core) as the count it stands for; 0 for a command without one.
int threads_of(const CLI::App& app) {
    for (const CLI::App* sub : app.get_subcommands()) {
        if (const int nested = threads_of(*sub)) return nested;
        const CLI::Option* opt = sub->get_option_no_throw("--threads");
        if (!opt) continue;
        const std::string text = opt->count() > 0 ? opt->results().back() : opt->get_default_str();
        try {
            return thread_count(text.empty() ? 0 : std::stoi(text));  // no default shown: every core, as each help says
        } catch (const std::exception&) {
            return 0;
        }
    }
    return 0;
}

}  // namespace

void record_run(CLI::App& app, int argc, char** argv) {
    Provenance& p = this_run();
    p.command.assign(argv, argv + argc);
    p.ranks = dist::ranks();
    p.cores = available_cores();  // a rank's share of its host's cores under mpirun (dist::init)
    // The libraries whose versions can change a number interp writes. MuJoCo and OpenBLAS say
    // theirs at run time (the shared library loaded); the header-only and Debian-packaged ones
    // are those this binary was built against.
    p.libraries["mujoco"] = mj_versionString();
    p.libraries["openblas"] = openblas_get_config();
    p.libraries["openblas_core"] = openblas_get_corename();
    if (const char* forced = std::getenv("OPENBLAS_CORETYPE")) p.libraries["openblas_coretype"] = forced;
    p.libraries["sentencepiece"] = INTERP_SENTENCEPIECE_VERSION;
    p.libraries["hnswlib"] = INTERP_HNSWLIB_VERSION;
    p.libraries["eigen"] = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                           std::to_string(EIGEN_MINOR_VERSION);
    // The thread count is known once the words are parsed, before the subcommand runs.
    app.parse_complete_callback([&app] { this_run().threads = threads_of(app); });
}

std::string version_text() {
    const Provenance& p = this_run();
    return "interp " + p.version + (p.commit.empty() ? std::string(" (commit unknown)") : " (" + p.commit + ", " + p.tree + " tree)");
}

}  // namespace interp::cli
