// CTRL-STEER's Tables 2 (height) and 3 (speed) as one resumable job: for each suite, every method
// of the tables — unsteered, static C = 5, 10, 20, PID, and the RL controllers — on the same seeds,
// written as one interp.eval/1 file per concept and suite (DIR/height-SUITE.json,
// DIR/speed-SUITE.json) that `interp report --eval` renders.
//
// The unsteered and static runs do not depend on the concept (the hook writes the same alpha
// whatever is measured), so they run once and appear in both files (their episodes' channel
// records, c_0 and c*, are height's in both). Each method's run is kept as a file of its own
// (DIR/parts/SUITE-SLUG.json, or SUITE-CONCEPT-SLUG.json for a method per concept) the moment it
// ends; a job started again over the same folder reuses the parts made with the same policy, set
// and seeds (and refuses parts made otherwise), so an interrupted job loses at most the run it was
// in.
//
// Under MPI every rank runs the job: rank 0 alone reads and writes the folder and says what is
// done; each run's episodes and the RL controllers to train are shared out over the ranks.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/steer/controller-spec.h"
#include "src/steer/eval-file.h"
#include "src/steer/eval-read.h"
#include "src/steer/rl.h"
#include "src/steer/runner.h"

namespace interp::steer {

// A method's controller on a suite for a concept: as the file records it, and the RL controllers
// it steers with (one per file of spec.rl, which the job fills in when it writes the part).
struct PaperController {
    ControllerSpec spec;
    std::vector<RlPolicy> rl;
};

// One row of the tables: a method and how to make its controllers for a concept.
struct PaperMethod {
    std::string name;  // "unsteered", "C=5", ..., "CTRL-STEER(PID)", "CTRL-STEER(RL)"
    std::string slug;  // its part's file name: "unsteered", "static-5", "pid", "rl"
    bool per_concept = true;
    // What makes its episodes (alpha, the PID gains, the RL training's parameters), recorded in its
    // part: a resumed job refuses a part made with other settings rather than reuse it.
    nlohmann::ordered_json settings = nlohmann::ordered_json::object();
    // The controller of `suite` for `quantity` (called when the part is not there yet: an RL
    // method trains its controllers here).
    std::function<PaperController(const sim::Suite& suite, SteerConcept quantity)> make;
};

// The static and PID rows with the paper's parameters (PID gains from `pid`).
std::vector<PaperMethod> paper_methods(const PidParams& pid);

struct PaperTableJob {
    const vla::PolicyModel* model = nullptr;
    std::vector<const sim::Suite*> suites;
    SetInfo set;  // the neurons both concepts steer (its concept is ignored)
    std::vector<uint64_t> seeds;
    int threads = 1;
    std::string out_dir;
    bool quiet = false;
};

// The eval files, concept outermost ("height" then "speed"), suite next, as written (on rank 0;
// none on the other ranks).
struct PaperTable {
    std::vector<EvalFile> files;
};

PaperTable run_paper_table(const PaperTableJob& job, const std::vector<PaperMethod>& methods);

// The RL rows: "CTRL-STEER(RL)" (warm-started from PID) and, with `ablation`, "RL (no PID init)".
// Their controllers are trained (train_rl_jobs: under MPI, on different ranks) per task, as the
// paper does, or one per suite when `per_task` is false, into DIR/rl/SUITE-CONCEPT-TASK[-nopid].json,
// and reused from there when a job is started again (a file trained for another policy or set is
// refused).
std::vector<PaperMethod> paper_rl_methods(const PaperTableJob& job, const RlTrainParams& params, bool per_task, bool ablation);

}  // namespace interp::steer
