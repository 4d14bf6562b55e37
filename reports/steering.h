// The steering section of a report, from evaluation results (interp.eval/1, read and checked by
// steer/eval-read.h). Per episode the metrics of CTRL-STEER are computed from the traces
// (steer/metrics.h): mean height, its 95th percentile and AAT for height; mean speed and SAT for
// speed; success. Tables give mean ± std across episodes per suite and method; figures show the
// concept's trace and alpha over time (mean across episodes) per method and success against the
// steered quantity.
#pragma once

#include <string>
#include <vector>

#include "reports/figures.h"
#include "src/steer/eval-read.h"

namespace interp::reports {

struct SteeringTable {
    std::string suite;
    std::vector<std::string> columns;             // metric names with units
    std::vector<std::vector<std::string>> rows;   // method, then "mean ± std" per column
};

struct SteeringSection {
    std::string concept_name;  // "height" or "speed"
    std::string source;
    std::vector<SteeringTable> tables;
    std::vector<Figure> figures;
    std::vector<std::string> captions;
};

// The tables of `eval`, and its figures drawn into `dir` with names prefixed by `tag`.
SteeringSection steering_section(const steer::EvalFile& eval, const std::string& dir, const std::string& tag);

}  // namespace interp::reports
