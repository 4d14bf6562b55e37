#include "reports/report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include <kainjow/mustache.hpp>

#include "core/atomic-file.h"
#include "core/error.h"
#include "reports/figures.h"
#include "reports/steering.h"

namespace fs = std::filesystem;
using kainjow::mustache::data;
using kainjow::mustache::mustache;

namespace interp {

extern const char* const kReportTemplate;  // report-template.cpp, generated from report.html.mustache

namespace {

std::string fixed(double v, int digits) {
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


}  // namespace

void report_write(const std::string& out_dir, const nlohmann::json& j, const std::string& path,
                  const std::vector<EvalFile>& evals, const ReportParams& params) {
    const std::string schema = j.value("schema", "");
    const bool is_set = schema == "interp.neuron_set/1";
    if (!is_set && schema != "interp.candidates/1")
        fail(path, ": schema '", schema, "', expected interp.candidates/1 or interp.neuron_set/1");
    const nlohmann::json& neurons = is_set ? j.at("considered") : j.at("neurons");
    const nlohmann::json& model = j.at("model");
    const nlohmann::json concept_json = j.value("concept", nlohmann::json::object());

    const fs::path out = fs::absolute(out_dir).lexically_normal();
    if (fs::exists(out) && !fs::is_empty(out) && !fs::exists(out / "index.html"))
        fail(out_dir, ": exists and holds something other than a report; choose another --out");
    AtomicFolder folder(out.string());
    const fs::path temp = folder.path();

    // Figures.
    const int layers = model.value("layers", 0);
    std::vector<int> per_layer(std::max(1, layers), 0);
    for (const auto& n : neurons) {
        const int l = n.at("layer").get<int>();
        if (l >= static_cast<int>(per_layer.size())) per_layer.resize(l + 1, 0);
        ++per_layer[l];
    }
    const std::string concept_name = concept_json.value("name", "concept");
    const Figure histogram = figure_layer_histogram(temp.string(), "layers.png", per_layer,
                                                    cat(neurons.size(), " candidates for '", concept_name, "'"));
    std::vector<std::string> tokens;  // heat-map rows: the keys of the cosines objects, in order
    if (!neurons.empty() && neurons[0].contains("cosines"))
        for (const auto& [token, value] : neurons[0]["cosines"].items()) tokens.push_back(token);
    const size_t columns = std::min<size_t>(params.heatmap_neurons, neurons.size());
    std::vector<std::vector<double>> cos(tokens.size(), std::vector<double>(columns, 0.0));
    std::vector<std::string> column_labels;
    for (size_t c = 0; c < columns; ++c) {
        column_labels.push_back(cat(neurons[c]["layer"].get<int>(), ":", neurons[c]["index"].get<int>()));
        for (size_t t = 0; t < tokens.size(); ++t) cos[t][c] = neurons[c]["cosines"].value(tokens[t], 0.0);
    }
    const Figure heatmap = figure_heatmap(temp.string(), "heatmap.png", cos, tokens, column_labels,
                                          "cosine of concept tokens to neurons", 0.0, 1.0);

    // The page.
    data page;
    page.set("concept", concept_name);
    page.set("model_name", fs::path(model.value("dir", "model")).filename().string());
    page.set("model_dir", model.value("dir", "?"));
    page.set("fingerprint", model.value("fingerprint", "?"));
    page.set("layers", std::to_string(layers));
    page.set("d_model", std::to_string(model.value("d_model", 0)));
    page.set("d_ff", std::to_string(model.value("d_ff", 0)));
    page.set("kind", is_set ? "neuron set" : "candidates");
    page.set("source", path);
    std::string words;
    for (const auto& w : concept_json.value("words", nlohmann::json::array())) words += (words.empty() ? "" : ", ") + w.get<std::string>();
    page.set("words", words);
    int kept = 0;
    for (const auto& n : neurons) kept += n.value("decision", n.value("suggested", "")) == "keep";
    page.set("summary", is_set ? cat(j.at("neurons").size(), " neurons in the set, from ", neurons.size(), " candidates considered")
                               : cat(neurons.size(), " candidates, ", kept, " suggested for keeping by purity"));
    page.set("histogram", figure_data(histogram));
    page.set("heatmap", figure_data(heatmap));
    page.set("heatmap_count", std::to_string(columns));
    kainjow::mustache::list steering;
    for (size_t i = 0; i < evals.size(); ++i) {
        const SteeringSection sec = steering_section(evals[i].first, evals[i].second, temp.string(), cat("steer", i + 1));
        data d;
        d.set("concept", sec.concept_name);
        d.set("source", sec.source);
        kainjow::mustache::list tables, figures;
        for (const auto& t : sec.tables) {
            data td;
            td.set("suite", t.suite);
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
            tables.push_back(td);
        }
        for (size_t f = 0; f < sec.figures.size(); ++f) {
            data fd = figure_data(sec.figures[f]);
            fd.set("caption", sec.captions[f]);
            figures.push_back(fd);
        }
        d.set("tables", tables);
        d.set("figures", figures);
        steering.push_back(d);
    }
    if (!steering.empty()) page.set("steering", steering);
    page.set("version", "0.1.0");

    kainjow::mustache::list rows;
    int rank = 0;
    for (const auto& n : neurons) {
        data row;
        row.set("rank", std::to_string(++rank));
        row.set("layer", std::to_string(n.at("layer").get<int>()));
        row.set("index", std::to_string(n.at("index").get<int>()));
        row.set("flat", std::to_string(n.value("flat", 0)));
        row.set("matched", n.value("matched_token", ""));
        row.set("cosine", fixed(n.value("cosine", 0.0), 3));
        row.set("purity", fixed(n.value("purity", 0.0), 2));
        row.set("decision", n.value("decision", n.value("suggested", "undecided")));
        if (!n.value("reason", "").empty()) row.set("reason", n.value("reason", ""));
        kainjow::mustache::list cosines, top;
        const nlohmann::json token_cosines = n.value("cosines", nlohmann::json::object());
        for (const auto& [token, value] : token_cosines.items()) {
            data c;
            c.set("token", token);
            c.set("value", fixed(value.get<double>(), 3));
            cosines.push_back(c);
        }
        std::string top_text;
        int shown = 0;
        for (const auto& t : n.value("top_tokens", nlohmann::json::array())) {
            const double p = t.value("p", 0.0);
            data d;
            d.set("piece", t.value("piece", ""));
            d.set("p", fixed(p, 3));
            d.set("width", fixed(std::clamp(p, 0.0, 1.0) * 100.0, 1));
            d.set("on", t.value("on_concept", false) ? data(true) : data(false));
            top.push_back(d);
            if (shown++ < 5) top_text += (top_text.empty() ? "" : "  ") + t.value("piece", "") + " " + fixed(p, 2);
        }
        row.set("cosines", cosines);
        row.set("top", top);
        row.set("top_text", top_text);
        rows.push_back(row);
    }
    page.set("neurons", rows);

    mustache tmpl{std::string(kReportTemplate)};
    if (!tmpl.is_valid()) fail("report: the page template is invalid: ", tmpl.error_message());
    write_file_atomic((temp / "index.html").string(), tmpl.render(page));

    folder.commit();
}

}  // namespace interp
