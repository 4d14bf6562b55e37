#include "reports/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include <kainjow/mustache.hpp>

#include "reports/figures.h"
#include "reports/steering.h"
#include "src/core/atomic-file.h"
#include "src/core/error.h"
#include "src/core/json-file.h"
#include "src/core/png.h"
#include "src/core/provenance.h"

namespace fs = std::filesystem;
using kainjow::mustache::data;
using kainjow::mustache::mustache;

namespace interp::reports {

// Generated from the files of the same names (reports/CMakeLists.txt).
extern const char* const kReportTemplate;  // report.html.mustache: index.html
extern const char* const kNeuronTemplate;  // neuron.html.mustache: a neuron's evidence page
extern const char* const kCardPartial;     // card.mustache: a neuron's card, on both
extern const char* const kStylePartial;    // style.css: both pages' style sheet

namespace {

std::string fixed(double v, int digits) {
    if (std::isnan(v)) return "n/a";  // undefined, as a correlation with a constant series
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

data figure_data(const Figure& f) {
    data d;
    d.set("file", f.file);
    d.set("width", std::to_string(f.width));
    d.set("height", std::to_string(f.height));
    return d;
}

// What a report shows of a candidates file or a neuron set.
struct Listing {
    bool is_set = false;
    const ModelInfo& model;
    const Concept& subject;
    const std::vector<Neuron>& neurons;  // the candidates, or every one a set considered
    size_t in_set = 0;
};

std::string concept_name(const Listing& l) { return l.subject.name.empty() ? "concept" : l.subject.name; }

Figure layers_figure(const Listing& l, const std::string& dir) {
    std::vector<int> per_layer(std::max<int64_t>(1, l.model.layers), 0);
    for (const Neuron& n : l.neurons) {
        if (n.layer >= static_cast<int64_t>(per_layer.size())) per_layer.resize(n.layer + 1, 0);
        ++per_layer[n.layer];
    }
    return figure_layer_histogram(dir, "layers.png", per_layer, cat(l.neurons.size(), " candidates for '", concept_name(l), "'"));
}

// Concept tokens (rows: the keys of the best neuron's cosines, in query order) x the best-ranked neurons.
Figure heatmap_figure(const Listing& l, const std::string& dir, size_t columns) {
    std::vector<std::string> tokens;
    if (!l.neurons.empty())
        for (const auto& [token, value] : l.neurons[0].cosines) tokens.push_back(token);
    std::vector<std::vector<double>> cos(tokens.size(), std::vector<double>(columns, 0.0));
    std::vector<std::string> labels;
    for (size_t c = 0; c < columns; ++c) {
        const Neuron& n = l.neurons[c];
        labels.push_back(neuron_name(n.layer, n.index));
        for (size_t t = 0; t < tokens.size(); ++t)
            for (const auto& [token, value] : n.cosines)
                if (token == tokens[t]) cos[t][c] = value;
    }
    return figure_heatmap(dir, "heatmap.png", cos, tokens, labels, "cosine of concept tokens to neurons", 0.0, 1.0);
}

std::string verdict_shown(const Listing& l, const Neuron& n) {
    return l.is_set ? verdict_name(n.decision) : n.suggest_keep ? "keep" : "reject";
}

void describe_source(data& page, const Listing& l, const std::string& path) {
    page.set("concept", concept_name(l));
    page.set("model_name", fs::path(l.model.dir.empty() ? "model" : l.model.dir).filename().string());
    page.set("model_dir", l.model.dir.empty() ? "?" : l.model.dir);
    page.set("fingerprint", l.model.fingerprint);
    page.set("layers", std::to_string(l.model.layers));
    page.set("d_model", std::to_string(l.model.d_model));
    page.set("d_ff", std::to_string(l.model.d_ff));
    page.set("kind", l.is_set ? "neuron set" : "candidates");
    page.set("source", path);
    std::string words;
    for (const auto& w : l.subject.words) words += (words.empty() ? "" : ", ") + w;
    page.set("words", words);
    int kept = 0;
    for (const Neuron& n : l.neurons) kept += verdict_shown(l, n) == "keep";
    page.set("summary", l.is_set ? cat(l.in_set, " neurons in the set, from ", l.neurons.size(), " candidates considered")
                                 : cat(l.neurons.size(), " candidates, ", kept, " suggested for keeping by purity"));
}

data steering_table_data(const SteeringTable& t) {
    data td;
    kainjow::mustache::list columns, rows;
    for (const auto& c : t.columns) {
        data cd;
        cd.set("name", c);
        columns.push_back(cd);
    }
    for (const auto& r : t.rows) {
        data rd;
        rd.set("method", r[0]);
        kainjow::mustache::list cells;
        for (size_t k = 1; k < r.size(); ++k) {
            data cell;
            cell.set("text", r[k]);
            cells.push_back(cell);
        }
        rd.set("cells", cells);
        rows.push_back(rd);
    }
    td.set("columns", columns);
    td.set("rows", rows);
    return td;
}

kainjow::mustache::list steering_data(const std::vector<steer::EvalFile>& evals, const std::string& dir) {
    kainjow::mustache::list steering;
    for (const SteeringSection& sec : steering_sections(evals, dir, "steer")) {
        data d;
        d.set("concept", sec.concept_name);
        d.set("suite", sec.suite);
        kainjow::mustache::list sources, figures;
        for (const std::string& s : sec.sources) {
            data sd;
            sd.set("path", s);
            sources.push_back(sd);
        }
        for (size_t f = 0; f < sec.figures.size(); ++f) {
            data fd = figure_data(sec.figures[f]);
            fd.set("caption", sec.captions[f]);
            figures.push_back(fd);
        }
        d.set("sources", sources);
        d.set("table", steering_table_data(sec.table));
        d.set("figures", figures);
        steering.push_back(d);
    }
    return steering;
}

// Per learning curve: the return and success over the iterations, and the concept and alpha.
kainjow::mustache::list rl_curve_data(const std::vector<steer::RlCurve>& curves, const std::string& dir) {
    kainjow::mustache::list out;
    for (size_t i = 0; i < curves.size(); ++i) {
        const steer::RlCurve& c = curves[i];
        const bool height = c.meta.quantity == steer::SteerConcept::height;
        Series ret{"return (mean per episode)", {}, {}, 0}, success{"success (%)", {}, {}, 1};
        Series level{height ? "height (m)" : "speed (cm/s)", {}, {}, 2}, alpha{"alpha (mean)", {}, {}, 3};
        for (const steer::RlIteration& it : c.iterations) {
            ret.x.push_back(it.iteration), ret.y.push_back(it.return_mean);
            success.x.push_back(it.iteration), success.y.push_back(100 * it.success_rate);
            level.x.push_back(it.iteration), level.y.push_back(it.metric_mean);
            alpha.x.push_back(it.iteration), alpha.y.push_back(it.alpha_mean);
        }
        const std::string tag = cat("rl", i + 1);
        const std::string start = c.meta.pid_init ? "iteration 0 is the PID warm start" : "no warm start";
        LineExtras right;
        right.right = {success};
        right.right_label = "success (%)";
        LineExtras alpha_right;
        alpha_right.right = {alpha};
        alpha_right.right_label = "alpha";
        data d;
        d.set("source", c.path);
        d.set("title", cat(steer::concept_name(c.meta.quantity), " on ", c.meta.suite, ", task ", c.meta.task, ", λ = ",
                           c.meta.lambda, ", ", start));
        kainjow::mustache::list figures;
        const std::pair<Figure, std::string> made[] = {
            {figure_lines(dir, tag + "-return.png", {ret}, "PPO iteration", "return", "learning curve: return and success", right),
             cat("Mean return per episode (the concept's value summed over the steps plus λ on success) and the success rate "
                 "per PPO iteration, on training seeds; ", start, ".")},
            {figure_lines(dir, tag + "-concept.png", {level}, "PPO iteration", height ? "height (m)" : "speed (cm/s)",
                          cat("the steered ", steer::concept_name(c.meta.quantity), " and alpha"), alpha_right),
             cat("The episodes' mean ", steer::concept_name(c.meta.quantity), " and α per iteration.")}};
        for (const auto& [figure, caption] : made) {
            data fd = figure_data(figure);
            fd.set("caption", caption);
            figures.push_back(fd);
        }
        d.set("figures", figures);
        out.push_back(d);
    }
    return out;
}

// Whether a difference in this field can change a number: the build, a library, a kernel, the
// renderer (not the thread or rank count, which interp's results do not depend on).
bool changes_numbers(const std::string& field) {
    for (const char* prefix : {"interp.", "libraries.", "kernels.", "renderer", "host.features"})
        if (field.rfind(prefix, 0) == 0) return true;
    return false;
}

// How each file the report renders was made, and a warning for each pair made differently in a
// way that can change numbers, each file against the first before it. A kernel or renderer is
// held against the first earlier file that records it: one a file does not record is none its
// step used (a set exported from the workbench ran no forward pass and rendered nothing).
data provenance_data(const std::vector<std::pair<std::string, Provenance>>& files) {
    kainjow::mustache::list rows, warnings;
    std::vector<std::pair<std::string, std::map<std::string, std::string>>> earlier;  // path, fields
    for (const auto& [path, p] : files) {
        data row;
        row.set("path", path);
        row.set("summary", provenance_summary(p));
        if (!provenance_empty(p)) {
            std::string words;
            for (const std::string& w : p.command) words += (words.empty() ? "" : " ") + w;
            row.set("command", words);
            std::map<size_t, std::string> differs;  // by the earlier file held against
            const std::map<std::string, std::string> fields = provenance_fields(p);
            for (const auto& [field, value] : fields) {
                if (!changes_numbers(field)) continue;
                // A kernel or renderer a file lacks is one its step did not use; a build or library
                // field it lacks is unknown, and unknown against known is a difference.
                const bool used_or_not = field.rfind("kernels.", 0) == 0 || field == "renderer";
                if (used_or_not && value.empty()) continue;
                for (size_t j = 0; j < earlier.size(); ++j) {
                    const auto it = earlier[j].second.find(field);
                    const std::string before = it == earlier[j].second.end() ? "" : it->second;
                    if (used_or_not && before.empty()) continue;
                    if (before != value)
                        differs[j] += cat(differs[j].empty() ? "" : "; ", field, " ", before.empty() ? "(none)" : before, " against ",
                                          value.empty() ? "(none)" : value);
                    break;
                }
            }
            for (const auto& [j, text] : differs) {
                data w;
                w.set("text", cat(earlier[j].first, " and ", path, " were made differently: ", text));
                warnings.push_back(w);
            }
            earlier.emplace_back(path, fields);
        }
        rows.push_back(row);
    }
    data d;
    d.set("files", rows);
    if (!warnings.empty()) d.set("warnings", warnings);
    d.set("this_run", provenance_summary(this_run()));
    return d;
}

// The file of a neuron's evidence page ("neuron-L3-95.html").
std::string evidence_page(const model::NeuronId& id) { return cat("neuron-L", id.layer, "-", id.index, ".html"); }

// Renders `page` through `text` (the style sheet and a neuron's card are its partials) into `path`.
void render(const char* text, data page, const std::string& path) {
    page.set("style_sheet", data(kainjow::mustache::partial([] { return std::string(kStylePartial); })));
    page.set("neuron_card", data(kainjow::mustache::partial([] { return std::string(kCardPartial); })));
    mustache tmpl{std::string(text)};
    if (!tmpl.is_valid()) fail("report: the page template is invalid: ", tmpl.error_message());
    write_file_atomic(path, tmpl.render(page));
}

data neuron_data(const Listing& l, const Neuron& n, int rank, const ReportParams& params);

// Per neuron of the listing the evidence covers: its own page (neuron-L3-95.html, its card and
// its evidence) and its row in the index's table; and the agreement of the purity suggestion
// with the evidence (moves with its word) over those with a word on an axis.
data evidence_data(const Listing& l, const ReportParams& params, const std::string& dir) {
    static const char* axis_names[] = {"x", "y", "z"};
    const steer::Evidence& e = *params.evidence;
    const std::map<steer::EvidenceStepKey, RgbImage>& frames = params.evidence_frames;
    std::set<std::string> written;  // frames shared by several neurons' top steps are written once
    std::vector<data> pages;
    kainjow::mustache::list rows;
    int both = 0, purity_only = 0, evidence_only = 0, neither = 0, untold = 0;
    for (size_t r = 0; r < l.neurons.size(); ++r) {
        const Neuron& n = l.neurons[r];
        const int k = e.find({n.layer, n.index});
        if (k < 0) continue;
        const steer::NeuronEvidence& ne = e.neurons[k];
        const std::string tag = cat("evidence-L", n.layer, "-", n.index);
        data page, row;
        data card = neuron_data(l, n, static_cast<int>(r) + 1, params);
        card.set("evidence_page", data(false));  // the page it is on
        page.set("card", card);
        page.set("file", evidence_page(ne.id));
        page.set("title", cat("layer ", n.layer, " · neuron ", n.index));
        kainjow::mustache::list figures;
        // Its activation over the episode of its top step, beside height and its word's command.
        if (!ne.top_steps.empty()) {
            const steer::EvidenceStep& top = ne.top_steps.front();
            const steer::EvidenceEpisode& ep = e.episodes[top.episode];
            Series activation{"activation", {}, {}, 0}, height{"height (m)", {}, {}, 1}, command{"", {}, {}, 2};
            for (size_t t = 0; t < ep.activations.size(); ++t) {
                const double step = static_cast<double>(ep.first_step + t);
                activation.x.push_back(step), activation.y.push_back(ep.activations[t][k]);
                height.x.push_back(step), height.y.push_back(ep.height_m[t]);
                if (ne.axis >= 0) command.x.push_back(step), command.y.push_back(100 * ep.command_m[t][ne.axis]);
            }
            LineExtras right;
            right.right = {height};
            if (ne.axis >= 0) command.label = cat("command ", axis_names[ne.axis], " (cm/step)"), right.right.push_back(command);
            right.right_label = ne.axis >= 0 ? "m, cm/step" : "height (m)";
            const Figure f = figure_lines(dir, tag + "-episode.png", {activation}, "control step", "activation",
                                          cat(ep.task_name, " seed ", ep.seed), right);
            data fd = figure_data(f);
            fd.set("caption", cat("Its activation at every step of ", ep.task_name, " seed ", ep.seed, " (the episode of its most active step, ",
                                  top.step, "), with the tool's height", ne.axis >= 0 ? cat(" and the command along ", axis_names[ne.axis]) : "",
                                  " on the right axis."));
            figures.push_back(fd);
        }
        Series counts{"steps", {}, {}, 0};
        for (size_t b = 0; b < ne.counts.size(); ++b) counts.x.push_back(0.5 * (ne.edges[b] + ne.edges[b + 1])), counts.y.push_back(ne.counts[b]);
        data hd = figure_data(figure_lines(dir, tag + "-histogram.png", {counts}, "activation", "steps", "activation distribution"));
        hd.set("caption", cat("Steps per activation bin over every step of the evidence (mean ", fixed(ne.mean, 3), ", std ", fixed(ne.std, 3), ")."));
        figures.push_back(hd);
        page.set("figures", figures);
        kainjow::mustache::list correlations;
        for (size_t c = 0; c < steer::kEvidenceCorrelations.size(); ++c) {
            data cd;
            cd.set("name", steer::kEvidenceCorrelations[c]);
            cd.set("value", fixed(ne.correlation[c], 2));
            correlations.push_back(cd);
        }
        if (!e.text) page.set("correlations", correlations), page.set("has_correlations", true);
        kainjow::mustache::list contexts;
        for (size_t c = 0; c < std::min<size_t>(10, ne.top_contexts.size()); ++c) {
            data cd;
            cd.set("line", std::to_string(ne.top_contexts[c].line + 1));
            cd.set("context", ne.top_contexts[c].context);
            cd.set("activation", fixed(ne.top_contexts[c].activation, 3));
            contexts.push_back(cd);
        }
        if (!contexts.empty()) page.set("contexts", contexts), page.set("has_contexts", true);
        if (ne.axis >= 0) {
            const std::optional<bool> moves = steer::moves_with_word(ne);
            page.set("axis", cat("r along its word's axis (", axis_names[ne.axis], ", ", ne.axis_sign > 0 ? "+" : "−", "): ",
                                 fixed(ne.axis_correlation, 2),
                                 !moves  ? " — the command never varied along it: the evidence cannot tell"
                                 : *moves ? " — moves with its word"
                                          : " — does not move with its word"));
            const bool keep = n.suggest_keep;
            if (!moves) ++untold;
            else (keep && *moves ? both : keep ? purity_only : *moves ? evidence_only : neither)++;
        }
        kainjow::mustache::list steps;
        for (size_t s = 0; s < std::min<size_t>(5, ne.top_steps.size()); ++s) {
            const steer::EvidenceStep& st = ne.top_steps[s];
            std::string phrase;
            for (const std::string& w : st.phrase) phrase += (phrase.empty() ? "" : " ") + w;
            data sd;
            sd.set("task", st.task);
            sd.set("instruction", e.episodes[st.episode].instruction);
            sd.set("seed", std::to_string(e.episodes[st.episode].seed));
            sd.set("step", std::to_string(st.step));
            sd.set("phrase", phrase);
            sd.set("activation", fixed(st.activation, 3));
            if (const auto f = frames.find({st.episode, st.step}); f != frames.end()) {
                // Shown at half size: a thumbnail that still shows where the tool is.
                const std::string file = cat("evidence-frame-", st.episode, "-", st.step, ".png");
                if (written.insert(file).second) png_write(dir + "/" + file, f->second.width, f->second.height, f->second.rgb);
                sd.set("frame", file);
                sd.set("frame_width", std::to_string(f->second.width / 2));
                sd.set("frame_height", std::to_string(f->second.height / 2));
            }
            steps.push_back(sd);
        }
        if (!steps.empty()) page.set("steps", steps), page.set("has_steps", true);
        if (!frames.empty()) page.set("has_frames", true);
        row.set("file", evidence_page(ne.id));
        row.set("name", cat("L", n.layer, ":", n.index));
        row.set("word", n.matched_token);
        row.set("purity", fixed(n.purity, 2));
        row.set("decision", verdict_shown(l, n));
        row.set("along", ne.axis < 0 ? std::string("—")
                                     : cat(axis_names[ne.axis], ne.axis_sign > 0 ? "+" : "−", " r ", fixed(ne.axis_correlation, 2),
                                           steer::moves_with_word(ne).value_or(false) ? " (moves)" : ""));
        row.set("max", fixed(ne.max, 3));
        rows.push_back(row);
        pages.push_back(page);
    }
    const std::string what = e.text ? "each neuron's activation at every token of the text file's lines, and the contexts where it is highest."
                                    : "each neuron's activation where the policy's phrase begins, at every step of its episodes.";
    for (size_t i = 0; i < pages.size(); ++i) {
        data& page = pages[i];
        page.set("model_name", fs::path(l.model.dir.empty() ? "model" : l.model.dir).filename().string());
        page.set("source", e.path);
        page.set("what", what);
        if (i > 0) page.set("previous", rows[i - 1].get("file")->string_value());
        if (i + 1 < pages.size()) page.set("next", rows[i + 1].get("file")->string_value());
        render(kNeuronTemplate, page, (fs::path(dir) / rows[i].get("file")->string_value()).string());
    }
    data d;
    d.set("pages", rows);
    d.set("source", e.path);
    d.set("what", what);
    if (!e.text) d.set("agreement", cat("Over the ", both + purity_only + evidence_only + neither, " neurons whose word is on an axis: purity suggests keeping ",
                           both + purity_only, ", the evidence (r along the word ≥ ", fixed(steer::kMovesWithWord, 1), ") ", both + evidence_only,
                           "; both keep ", both, ", both drop ", neither, ", purity alone keeps ", purity_only, ", the evidence alone ",
                           evidence_only, ".",
                           untold ? cat(" For ", untold, " more the command never varied along the word's axis: the evidence cannot tell.") : std::string(),
                           " filter --auto uses purity and cosine only."));
    return d;
}

// A neuron's table row and card.
data neuron_data(const Listing& l, const Neuron& n, int rank, const ReportParams& params) {
    data row;
    if (params.evidence && params.evidence->find({n.layer, n.index}) >= 0) row.set("evidence_page", evidence_page({n.layer, n.index}));
    if (const auto it = params.bottom_tokens.find({n.layer, n.index}); it != params.bottom_tokens.end()) {
        kainjow::mustache::list bottom;
        for (const auto& [piece, logit] : it->second) {
            data b;
            b.set("piece", piece);
            b.set("logit", fixed(logit, 2));
            bottom.push_back(b);
        }
        row.set("bottom", bottom);
        row.set("has_bottom", true);
    }
    row.set("rank", std::to_string(rank));
    row.set("layer", std::to_string(n.layer));
    row.set("index", std::to_string(n.index));
    row.set("flat", std::to_string(n.flat));
    row.set("matched", n.matched_token);
    row.set("cosine", fixed(n.cosine, 3));
    row.set("purity", fixed(n.purity, 2));
    row.set("decision", verdict_shown(l, n));
    if (!n.reason.empty()) row.set("reason", n.reason);
    kainjow::mustache::list cosines, top;
    for (const auto& [token, value] : n.cosines) {
        data c;
        c.set("token", token);
        c.set("value", fixed(value, 3));
        cosines.push_back(c);
    }
    std::string top_text;
    for (size_t j = 0; j < n.top_tokens.size(); ++j) {
        const TopToken& t = n.top_tokens[j];
        data d;
        d.set("piece", t.piece);
        d.set("p", fixed(t.prob, 3));
        d.set("width", fixed(std::clamp(double(t.prob), 0.0, 1.0) * 100.0, 1));
        d.set("on", t.on_concept ? data(true) : data(false));
        top.push_back(d);
        if (j < 5) top_text += (top_text.empty() ? "" : "  ") + t.piece + " " + fixed(t.prob, 2);
    }
    row.set("cosines", cosines);
    row.set("top", top);
    row.set("top_text", top_text);
    return row;
}

void write_report(const std::string& out_dir, const Listing& l, const std::string& path, const std::vector<steer::EvalFile>& evals,
                  const ReportParams& params) {
    const fs::path out = fs::absolute(out_dir).lexically_normal();
    if (fs::exists(out) && !fs::is_empty(out) && !fs::exists(out / "index.html"))
        fail(out_dir, ": exists and holds something other than a report; choose another --out");
    AtomicFolder folder(out.string());
    const std::string dir = folder.path();

    data page;
    describe_source(page, l, path);
    const size_t columns = std::min<size_t>(params.heatmap_neurons, l.neurons.size());
    page.set("histogram", figure_data(layers_figure(l, dir)));
    page.set("heatmap", figure_data(heatmap_figure(l, dir, columns)));
    page.set("heatmap_count", std::to_string(columns));
    const kainjow::mustache::list steering = steering_data(evals, dir);
    if (!steering.empty()) page.set("steering", steering);
    const kainjow::mustache::list curves = rl_curve_data(params.rl_curves, dir);
    if (!curves.empty()) page.set("rl_curves", curves);
    if (params.evidence) page.set("evidence", evidence_data(l, params, dir));
    std::vector<std::pair<std::string, Provenance>> made;
    // The listing's struct was read from `path` (when it names a file: a caller may render one it made).
    made.emplace_back(path, fs::is_regular_file(path) ? provenance_of(json_read_file(path)) : Provenance{});
    for (const steer::EvalFile& e : evals) made.emplace_back(e.path, provenance_of(e.document));
    for (const steer::RlCurve& c : params.rl_curves) made.emplace_back(c.path, c.provenance);
    if (params.evidence) made.emplace_back(params.evidence->path, params.evidence->provenance);
    page.set("provenance", provenance_data(made));
    kainjow::mustache::list rows;
    for (size_t i = 0; i < l.neurons.size(); ++i) rows.push_back(neuron_data(l, l.neurons[i], static_cast<int>(i) + 1, params));
    page.set("neurons", rows);
    render(kReportTemplate, page, (fs::path(dir) / "index.html").string());
    folder.commit();
}

}  // namespace

void report_write(const std::string& out_dir, const Candidates& c, const std::string& path, const std::vector<steer::EvalFile>& evals,
                  const ReportParams& params) {
    write_report(out_dir, Listing{false, c.model, c.subject, c.neurons, 0}, path, evals, params);
}

void report_write(const std::string& out_dir, const NeuronSet& s, const std::string& path, const std::vector<steer::EvalFile>& evals,
                  const ReportParams& params) {
    write_report(out_dir, Listing{true, s.model, s.subject, s.considered.empty() ? s.neurons : s.considered, s.neurons.size()}, path, evals, params);
}

}  // namespace interp::reports
