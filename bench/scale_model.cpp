// The cost model of scale-out (bench/RESULTS.md, "Scale-out"): wall times on 1, 8 and 64 nodes of
// this machine's kind for the whole OpenVLA-7B projection, a LLaMA-2-70B projection, and the
// paper's full tables with a 7B-shaped policy, from times measured on one node (given as options,
// each with where it was measured). The work is cut into the units interp cuts it into and shared
// with dist::share itself, so the imbalance of the real partition is in the figures: a job's wall
// time is the startup plus its slowest rank's share.
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "interp/projection.h"
#include "src/core/progress.h"
#include "src/dist/cluster.h"
#include "src/core/provenance.h"

namespace {

// The most any rank's share costs, for `ranks` ranks.
double slowest_share(const std::vector<double>& costs, int ranks) {
    double most = 0;
    for (int r = 0; r < ranks; ++r) {
        const auto [begin, end] = interp::dist::share(costs, r, ranks);
        double mine = 0;
        for (int64_t u = begin; u < end; ++u) mine += costs[u];
        most = std::max(most, mine);
    }
    return most;
}

// interp project's units: each layer's neurons in pieces of kProjectionBlock, costing
// seconds_per_neuron each.
std::vector<double> projection_units(int layers, int64_t d_ff, double seconds_per_neuron) {
    std::vector<double> units;
    for (int l = 0; l < layers; ++l)
        for (int64_t b = 0; b < d_ff; b += interp::kProjectionBlock)
            units.push_back(static_cast<double>(std::min(d_ff, b + interp::kProjectionBlock) - b) * seconds_per_neuron);
    return units;
}

struct SuiteShape {
    const char* name;
    int tasks;
    double mean_steps;  // control steps per episode, measured
};

// "0:23", "38:50", "7.2 h", "3.1 days"
std::string readable(double seconds) {
    char text[32];
    if (seconds < 3600) return interp::format_duration(seconds);
    if (seconds < 48 * 3600)
        std::snprintf(text, sizeof text, "%.1f h", seconds / 3600);
    else
        std::snprintf(text, sizeof text, "%.1f days", seconds / 86400);
    return text;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Scale-out cost model: wall times on 1, 8 and 64 nodes from one node's measured times"};
    double layer_s = 5.6, step_s = 3.6, startup_s = 1.0;
    int seeds = 50, rl_episodes = 88;
    app.add_option("--layer-s", layer_s, "Seconds per OpenVLA-7B layer projected on one node (bench/projection, BF16 kernel)")
        ->capture_default_str();
    app.add_option("--step-s", step_s, "Seconds per control step of a 7B-shaped policy on one node")->capture_default_str();
    app.add_option("--startup-s", startup_s, "Seconds to start the ranks and open the inputs")->capture_default_str();
    app.add_option("--seeds", seeds, "Evaluation seeds per task")->capture_default_str();
    app.add_option("--rl-episodes", rl_episodes, "Episodes per RL controller's training (warm start + PPO)")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());

    const int nodes[] = {1, 8, 64};
    // OpenVLA-7B: 32 layers of 11008 neurons, 32064 vocabulary rows of 4096. LLaMA-2-70B: 80 of
    // 28672, 32000 rows of 8192, so that a neuron's logits cost 32000·8192 / (32064·4096) as much.
    const double neuron_7b = layer_s / 11008, neuron_70b = neuron_7b * (32000.0 * 8192) / (32064.0 * 4096);
    const std::vector<double> p7 = projection_units(32, 11008, neuron_7b), p70 = projection_units(80, 28672, neuron_70b);

    // The paper's tables on this repo's suites (their tasks, and the mean episode length measured
    // over every episode of the minivla paper tables): per suite, 4 concept-free runs (unsteered,
    // C = 5, 10, 20) and PID and RL for each of 2 concepts, each over tasks × seeds episodes; and
    // RL's controllers, one per task and concept, each trained on one rank.
    const SuiteShape suites[] = {{"spatial", 8, 163.3}, {"object", 7, 196.6}, {"goal", 10, 170.6}, {"long", 6, 413.7}};

    std::printf("%-44s %12s %12s %12s\n", "job (nodes of this machine's kind)", "1 node", "8 nodes", "64 nodes");
    auto row = [&](const char* name, auto&& wall) {
        std::printf("%-44s", name);
        for (int n : nodes) std::printf(" %12s", readable(wall(n)).c_str());
        std::printf("\n");
    };
    row("project OpenVLA-7B (32 x 11008 neurons)", [&](int n) { return startup_s + slowest_share(p7, n); });
    row("project LLaMA-2-70B (80 x 28672 neurons)", [&](int n) { return startup_s + slowest_share(p70, n); });
    auto tables = [&](int n, bool with_rl_training) {
        double wall = startup_s;
        for (const SuiteShape& s : suites) {
            const std::vector<double> episodes(s.tasks * seeds, s.mean_steps * step_s);
            wall += (4 + 2 * 2) * slowest_share(episodes, n);
            if (with_rl_training) {
                const std::vector<double> controllers(s.tasks, rl_episodes * s.mean_steps * step_s);
                wall += 2 * slowest_share(controllers, n);
            }
        }
        return wall;
    };
    row("paper tables, 7B policy: evaluation", [&](int n) { return tables(n, false); });
    row("paper tables, 7B policy: with RL training", [&](int n) { return tables(n, true); });
    std::printf("(inputs: %.2f s per 7B layer, %.2f s per 7B policy step, %.1f s startup, %d seeds, %d episodes per RL "
                "controller)\n",
                layer_s, step_s, startup_s, seeds, rl_episodes);
    return 0;
}
