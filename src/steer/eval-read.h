// The one reader of evaluation results (schema interp.eval/1, written by steer/eval-file.h): the
// report's steering section, `interp eval`'s paper tables and the paper-table job's resumed parts
// read eval files only through it. Every field read is checked, and a fault is one line naming
// the file and the field ("eval.json: episodes[2].trace.height_m[17]: expected a finite number in
// [-100, 100], got 9.2e+18"); docs/DESIGN.md gives the schema and the ranges.
//
// Required: "schema", "concept" ("height" or "speed"), and a non-empty "episodes", each with
// "suite", "method", "success" and a "trace" holding the concept's series. Everything else is
// optional, as files of earlier versions lack it, and defaults as the writer's constants do.
// The file's "summary" is not read: summaries are recomputed from the episodes
// (steer/eval-summary.h), the one place they come from.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "src/steer/eval-file.h"
#include "src/steer/eval-summary.h"
#include "src/steer/metrics.h"

namespace interp::steer {

// The ranges the reader accepts: a tool in the suites' scenes stays within a metre or two of the
// table, so a height beyond +-100 m or a speed beyond 100 m/s is damage, not data.
inline constexpr double kEvalHeightBoundM = 100.0;
inline constexpr double kEvalSpeedBoundCmS = 1e4;
inline constexpr double kEvalAlphaBound = 1e6;

struct EvalEpisode {
    std::string suite, method, task_name;
    int control = -1;   // a random control set's index; -1: the neuron set
    int64_t task = -1;  // -1: not recorded
    uint64_t seed = 0;
    bool success = false;
    std::vector<double> height_m, speed_cm_s, alpha;  // per execution step; alpha may be empty
    // 3 values (x, y, z) per step, each may be empty (files of earlier versions lack them).
    std::vector<double> position_m, command_m, hook_effect_m;
};

struct EvalFile {
    std::string path;
    std::string concept_name;  // the first channel's: "height" or "speed"
    double dt_s = 0.05, height_threshold_m = 0.0;
    std::vector<EvalEpisode> episodes;  // non-empty
    // The document as read (checked), for the paper-table job, which compares a part's header
    // with the run it resumes and joins parts into one file.
    nlohmann::ordered_json document;
};

// Reads and checks `path`; throws Error naming the file and the field.
EvalFile eval_read(const std::string& path);
// The same for a document already in memory, named `path` in errors.
EvalFile eval_from_json(nlohmann::ordered_json document, const std::string& path);

// What the file records of how it was run, for running it again (interp reproduce): the policy,
// the sets and controls, each method's controllers, the seeds. Throws Error naming the field when
// one is malformed, or when the file lacks what a run needs ("methods": files from before
// interp recorded its controllers).
EvalInfo eval_info(const EvalFile& file);

// The file's episodes as the summaries see them, their metrics computed from the traces.
std::vector<EpisodeRecord> episode_records(const EvalFile& file);

}  // namespace interp::steer
