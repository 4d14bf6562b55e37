// interp report: a self-contained HTML page (index.html, inline CSS, a few lines of vanilla JS
// to sort the table) with PNG figures beside it, from a candidates or neuron-set file: overview
// figures (candidates per layer, concept-token x neuron cosine heat map), a sortable neuron table
// and a card per neuron (decision, reason, purity, cosines, top tokens with probability bars),
// and, given evaluation results, the steering section (tables in the paper's format, figures);
// given RL learning curves, their figures.
// The page is rendered from reports/report.html.mustache, built into the binary.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "interp/neuron-set.h"
#include "src/steer/eval-read.h"
#include "src/steer/evidence-frames.h"
#include "src/steer/evidence-read.h"
#include "src/steer/rl.h"

namespace interp::reports {

struct ReportParams {
    int heatmap_neurons = 40;  // columns of the heat map: the best-ranked neurons
    std::vector<steer::RlCurve> rl_curves;  // learning curves (interp train-rl) for the RL section
    // Activation evidence (interp evidence) for the neurons it covers: a page per neuron,
    // neuron-L3-95.html (its card, its activation over the episode of its top step beside height
    // and its word's command, its histogram, correlations and top steps), and in index.html a
    // table linking them and the agreement of purity with the evidence.
    std::optional<steer::Evidence> evidence;
    // The scene at some of its steps (steer/evidence-frames.h), by (episode, step): shown beside
    // the top steps that have one.
    std::map<steer::EvidenceStepKey, RgbImage> evidence_frames;
    // Per neuron, the tokens its value vector pushes down most (interp/projection.h, bottom_tokens),
    // as (piece, logit): shown on its card beside the top tokens.
    std::map<model::NeuronId, std::vector<std::pair<std::string, float>>> bottom_tokens;
};

// Writes OUT_DIR/index.html and its figures, atomically (a folder built beside OUT_DIR and renamed
// into place; an existing report there is replaced, any other non-empty folder refused), from
// candidates or a neuron set read from `path` (interp/neuron-set.h); `evals` are evaluation
// results (interp.eval/1, read by steer/eval-read.h), for the steering section.
void report_write(const std::string& out_dir, const Candidates& candidates, const std::string& path,
                  const std::vector<steer::EvalFile>& evals = {}, const ReportParams& params = {});
void report_write(const std::string& out_dir, const NeuronSet& set, const std::string& path,
                  const std::vector<steer::EvalFile>& evals = {}, const ReportParams& params = {});

}  // namespace interp::reports
