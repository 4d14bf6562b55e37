#include "interp/text-evidence.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "src/core/error.h"
#include "src/core/provenance.h"
#include "src/core/stats.h"

namespace interp {

namespace {

using Json = nlohmann::ordered_json;

struct Seen {
    size_t line, position;
    double activation;
};

}  // namespace

nlohmann::ordered_json text_evidence_json(const model::Engine& engine, const std::vector<std::string>& lines, const TextEvidenceParams& p) {
    const model::Checkpoint& ck = engine.checkpoint();
    const model::Tokenizer& tokenizer = ck.tokenizer();
    if (!tokenizer.available()) fail(ck.dir(), ": has no tokenizer.model: evidence needs it to read ", p.text_file);
    if (lines.empty()) fail(p.text_file, ": no line of text to read");
    const int64_t f = ck.config().d_ff;
    std::vector<std::vector<Seen>> seen(p.neurons.size());
    std::vector<std::vector<int64_t>> ids_of(lines.size());
    for (size_t l = 0; l < lines.size(); ++l) {
        std::vector<int64_t>& ids = ids_of[l];
        ids = tokenizer.encode(lines[l]);
        ids.insert(ids.begin(), tokenizer.bos_id());
        model::EngineState state = engine.new_state();
        state.record_all = true;
        engine.forward(state, ids, false);
        for (size_t n = 0; n < p.neurons.size(); ++n)
            for (size_t t = 1; t < ids.size(); ++t)  // the BOS is the same in every line
                seen[n].push_back({l, t, state.activations[p.neurons[n].layer][t * f + p.neurons[n].index]});
    }
    // A line with the token at `position` marked.
    auto context = [&](size_t line, size_t position) {
        std::string text;
        const std::vector<int64_t>& ids = ids_of[line];
        for (size_t t = 1; t < ids.size(); ++t) {
            const std::string piece = tokenizer.decode({ids[t]});
            const bool word = tokenizer.piece(ids[t]).rfind("\xe2\x96\x81", 0) == 0;
            std::string shown = t == position ? "«" + piece + "»" : piece;
            text += (word && t > 1 ? " " : "") + shown;
        }
        return text;
    };
    Json neurons = Json::array();
    for (size_t n = 0; n < p.neurons.size(); ++n) {
        std::vector<double> a;
        for (const Seen& s : seen[n]) a.push_back(s.activation);
        const Histogram histogram = histogram_of(a, p.bins);
        std::vector<Seen> top = seen[n];
        const size_t k = std::min<size_t>(p.top_contexts, top.size());
        std::partial_sort(top.begin(), top.begin() + k, top.end(), [](const Seen& x, const Seen& y) {
            return x.activation != y.activation ? x.activation > y.activation : std::tie(x.line, x.position) < std::tie(y.line, y.position);
        });
        Json contexts = Json::array();
        for (size_t i = 0; i < k; ++i)
            contexts.push_back({{"line", top[i].line},
                                {"position", top[i].position},
                                {"piece", tokenizer.piece(ids_of[top[i].line][top[i].position])},
                                {"activation", top[i].activation},
                                {"context", context(top[i].line, top[i].position)}});
        neurons.push_back({{"layer", p.neurons[n].layer},
                           {"index", p.neurons[n].index},
                           {"word", n < p.words.size() ? p.words[n] : ""},
                           {"mean", mean_of(a)},
                           {"std", sample_std(a)},
                           {"min", histogram.lo},
                           {"max", histogram.hi},
                           {"histogram", {{"edges", histogram.edges}, {"counts", histogram.counts}}},
                           {"top_contexts", std::move(contexts)}});
    }
    return {{"schema", "interp.evidence/1"},
            {"provenance", provenance_json(this_run())},
            {"kind", "text"},
            {"model", {{"dir", ck.dir()}, {"fingerprint", ck.fingerprint()}}},
            {"source", p.source},
            {"text_file", p.text_file},
            {"lines", lines.size()},
            {"position", "every token of every line (the BOS left out), as the model computes it unhooked"},
            {"neurons", std::move(neurons)}};
}

}  // namespace interp
