// interp report: an HTML page with PNG figures from candidates or a neuron set (reports/report.h).
#include <algorithm>
#include <cstdio>
#include <memory>

#include "interp/match.h"
#include "interp/projection.h"
#include "reports/report.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/core/error.h"
#include "src/steer/evidence-frames.h"
#include "src/vla/policy-model.h"

namespace interp::cli {

namespace {

// Each listed neuron's 8 most pushed-down tokens, for its card.
void add_bottom_tokens(reports::ReportParams& params, const model::Checkpoint& ck, const std::vector<Neuron>& neurons,
                       const ProjectionOptions& reading) {
    for (const Neuron& n : neurons) {
        std::vector<std::pair<std::string, float>>& out = params.bottom_tokens[{n.layer, n.index}];
        for (const auto& [id, logit] : bottom_tokens(ck, n.layer, n.index, 8, reading))
            out.emplace_back(ck.tokenizer().available() ? ck.tokenizer().piece(id) : cat("<", id, ">"), logit);
    }
}

// The scene at each evidence neuron's `per_neuron` top steps, when `model_dir` is the policy the
// evidence was made with (its episodes are run again, with the options they were made with, up to
// those steps and must act as recorded). An OpenVLA policy's only when `asked`: each step it runs
// again is an action (15–40 s at the 7B shapes here).
void add_evidence_frames(reports::ReportParams& params, const std::string& model_dir, int per_neuron, bool asked, bool quiet) {
    const steer::Evidence& e = *params.evidence;
    if (e.text || per_neuron <= 0) return;
    if (e.openvla && !asked) {
        warn("report: no frames of OpenVLA's top steps (each re-runs its episode up to that step, an action per step); "
             "give --step-frames N to render them");
        return;
    }
    std::unique_ptr<vla::PolicyModel> opened;
    try {
        opened = vla::policy_open(model_dir, e.openvla.value_or(vla::OpenVlaOptions{}), 0);  // the steps replay one at a time: every core
    } catch (const Error& err) {
        warn(cat("report: no frames of the top steps: ", err.what()));
        return;
    }
    std::vector<steer::EvidenceStepKey> steps;
    for (const steer::NeuronEvidence& n : e.neurons)
        for (size_t s = 0; s < std::min<size_t>(per_neuron, n.top_steps.size()); ++s) steps.emplace_back(n.top_steps[s].episode, n.top_steps[s].step);
    std::sort(steps.begin(), steps.end());
    steps.erase(std::unique(steps.begin(), steps.end()), steps.end());
    params.evidence_frames = steer::evidence_frames(*opened, e, steps, 320, 240, quiet);
}

}  // namespace

void add_report_command(CLI::App& app) {
    auto* cmd = app.add_subcommand("report", "Write an HTML report with PNG figures for candidates or a neuron set");
    struct Options {
        std::string cache, model, candidates, set, out, evidence;
        std::vector<std::string> evals, rl_curves;
        int step_frames = 3;
        bool quiet = false;
    };
    static Options o;
    cmd->add_option("--model", o.model, "The checkpoint the neurons belong to (checked against the file's fingerprint)")->required();
    cmd->add_option("--cache", o.cache, "Projection cache (checked to belong to the model)");
    auto* cand = cmd->add_option("--candidates", o.candidates, "Candidates file from interp match");
    cmd->add_option("--set", o.set, "Neuron set from interp filter")->excludes(cand);
    cmd->add_option("--eval", o.evals, "Evaluation results (interp.eval/1) for the steering section; repeatable");
    cmd->add_option("--evidence", o.evidence, "Activation evidence (interp evidence): a page per neuron it covers, linked from the report");
    auto* frames = cmd->add_option("--step-frames", o.step_frames, "With a policy's --evidence: each neuron's top steps shown with the scene at "
                                                                   "that moment, rendered by running the episodes again (0: none; "
                                                                   "for OpenVLA's evidence, only when given)")
                       ->capture_default_str()
                       ->check(non_negative());
    cmd->add_option("--rl-curve", o.rl_curves, "A learning curve (interp train-rl's NAME.curve.json) to plot; repeatable");
    cmd->add_option("-o,--out", o.out, "Folder to write (index.html and *.png)")->required()->check(output_path(Output::folder));
    cmd->add_flag("-q,--quiet", o.quiet, "No progress bar while --step-frames runs episodes again");
    cmd->callback([frames] {
        if (o.candidates.empty() && o.set.empty()) fail("report: give --candidates or --set");
        model::Checkpoint ck(o.model);
        // The bottom tokens are read as the cache read the top ones (raw, or through model.norm).
        ProjectionOptions reading;
        if (!o.cache.empty()) {
            const ProjectionCache cache(o.cache);
            cache.check_model(ck);
            reading = cache.options();
        }
        std::vector<steer::EvalFile> evals;
        for (const auto& e : o.evals) evals.push_back(steer::eval_read(e));
        reports::ReportParams params;
        for (const auto& c : o.rl_curves) params.rl_curves.push_back(steer::rl_curve_read(c));
        if (!o.evidence.empty()) {
            params.evidence = steer::evidence_read(o.evidence);
            if (params.evidence->fingerprint != ck.fingerprint())
                fail(o.evidence, ": made with the ", params.evidence->text ? "model " : "policy ", params.evidence->fingerprint, ", not ",
                     o.model, " (", ck.fingerprint(), ")");
            add_evidence_frames(params, o.model, std::min(o.step_frames, 5), frames->count() > 0, o.quiet);  // the report lists 5 top steps
        }
        if (!o.set.empty()) {
            const NeuronSet set = neuron_set_read(o.set);
            neurons_check_fit(set.model, set.considered, o.set, model_info(ck));
            neurons_check_fit(set.model, set.neurons, o.set, model_info(ck));
            add_bottom_tokens(params, ck, set.considered.empty() ? set.neurons : set.considered, reading);
            reports::report_write(o.out, set, o.set, evals, params);
        } else {
            const Candidates candidates = candidates_read(o.candidates);
            neurons_check_fit(candidates.model, candidates.neurons, o.candidates, model_info(ck));
            add_bottom_tokens(params, ck, candidates.neurons, reading);
            reports::report_write(o.out, candidates, o.candidates, evals, params);
        }
        std::printf("wrote %s/index.html\n", o.out.c_str());
    });
}

}  // namespace interp::cli
