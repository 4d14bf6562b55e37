// The steering sections of a report, from evaluation results (interp.eval/1, read and checked by
// steer/eval-read.h). The episodes of every file given are pooled by concept and suite, so that
// several files of one suite (the demo's static and PID runs, a paper table's parts) are compared
// side by side: one section per (concept, suite), with
//   - one table: every method with the neuron set, the concept's metrics and success as mean
//     [95% bootstrap interval], the paired difference from unsteered, and the axis the hook moves
//     the command along;
//   - one figure per metric with every method side by side (intervals as bars, unsteered as the
//     reference line; success on 0-100%, heights from 0);
//   - the concept over time, averaged over the episodes still running (their count on the right
//     axis), with c*; and alpha over time;
//   - with static runs at several alpha, the dose-response of the effect and of success;
//   - with random control sets, the set's effect against theirs.
// The numbers are those of `interp eval` (steer/eval-summary.h), recomputed from the episodes.
// An episode given twice (the same method, set, task and seed in two files) counts once.
#pragma once

#include <string>
#include <vector>

#include "reports/figures.h"
#include "src/steer/eval-read.h"

namespace interp::reports {

struct SteeringTable {
    std::vector<std::string> columns;             // metric names with units
    std::vector<std::vector<std::string>> rows;   // method, then a cell per column
};

struct SteeringSection {
    std::string concept_name;  // "height" or "speed"
    std::string suite;
    std::vector<std::string> sources;  // the files its episodes came from
    SteeringTable table;
    std::vector<Figure> figures;
    std::vector<std::string> captions;
};

// The sections of `evals`, their figures drawn into `dir` with names prefixed by `tag`.
std::vector<SteeringSection> steering_sections(const std::vector<steer::EvalFile>& evals, const std::string& dir,
                                               const std::string& tag);

}  // namespace interp::reports
