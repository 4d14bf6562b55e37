// The steering section of a report, from evaluation results (schema interp.eval/1):
//
//   {"schema": "interp.eval/1", "concept": "height" | "speed", "dt_s": 0.05,
//    "height_threshold_m": 0.25,            // h_th for AAT (height runs)
//    "episodes": [{"suite": "spatial", "task": 0, "seed": 7, "method": "PID", "success": true,
//                  "trace": {"height_m": [...], "speed_cm_s": [...], "alpha": [...]}}, ...]}
//
// Traces hold one value per control step after the warm-up. Per episode the metrics of
// CTRL-STEER are computed from the traces: mean height, its 95th percentile and AAT (area of
// height above h_th, m·s) for height; mean speed and SAT = mean(s - 20 | s > 20 cm/s) for speed;
// success. Tables give mean ± std across episodes per suite and method; figures show the
// concept's trace and alpha over time (mean across episodes) per method and success against
// the steered quantity.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reports/figures.h"

namespace interp {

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

// Validates `eval` (read from `path`) and draws its figures into `dir` with names prefixed by `tag`.
// Throws Error naming the file and the field at fault.
SteeringSection steering_section(const nlohmann::json& eval, const std::string& path, const std::string& dir,
                                 const std::string& tag);

}  // namespace interp
