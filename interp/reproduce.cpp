#include "interp/reproduce.h"

#include <cstring>
#include <filesystem>

#include "interp/concepts.h"
#include "interp/filter.h"
#include "interp/match.h"
#include "interp/neuron-set.h"
#include "interp/projection-cache.h"
#include "interp/projection.h"
#include "src/core/error.h"
#include "src/core/gemm-bf16.h"
#include "src/core/json-diff.h"
#include "src/core/json-file.h"
#include "src/model/checkpoint.h"

namespace fs = std::filesystem;

namespace interp {

namespace {

using Json = nlohmann::ordered_json;

// A file's JSON without its provenance: the result it records.
Json result_of(Json j) {
    j.erase("provenance");
    return j;
}

// The options the cache records, the bf16 kernel replaced by f32 where this CPU lacks it.
ProjectionOptions cache_options(const ProjectionCache& cache, std::vector<std::string>& changed) {
    ProjectionOptions o = cache.options();
    if (o.kernel == ProjectionKernel::bf16 && !gemm_bf16_available()) {
        changed.push_back("kernel: the cache was made by the bf16 kernel; this CPU lacks AVX512-BF16, so the f32 path runs");
        o.kernel = ProjectionKernel::f32;
    }
    return o;
}

// Where row `row` of the cache first differs from neuron `n` of the projection, or "".
std::string row_difference(const ProjectionCache& cache, int64_t row, const LayerProjection& p, int64_t n) {
    auto same = [](float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; };
    for (int64_t j = 0; j < cache.k(); ++j)
        if (cache.topk_id(row, j) != p.topk_ids[n * p.k + j])
            return cat("topk_ids[", j, "]: ", cache.topk_id(row, j), " recorded, ", p.topk_ids[n * p.k + j], " now");
    for (int64_t j = 0; j < cache.k(); ++j)
        if (!same(cache.topk_prob(row, j), p.topk_probs[n * p.k + j]))
            return cat("topk_probs[", j, "]: ", cache.topk_prob(row, j), " recorded, ", p.topk_probs[n * p.k + j], " now");
    if (!same(cache.lse(row), p.lse[n])) return cat("lse: ", cache.lse(row), " recorded, ", p.lse[n], " now");
    if (!same(cache.sem_norm(row), p.sem_norm[n])) return cat("sem_norm: ", cache.sem_norm(row), " recorded, ", p.sem_norm[n], " now");
    if (cache.has_sem()) {
        std::vector<float> sem(p.d_model);
        cache.sem_row(row, sem.data());
        for (int64_t d = 0; d < p.d_model; ++d)
            if (!same(sem[d], p.sem[n * p.d_model + d])) return cat("sem[", d, "]: ", sem[d], " recorded, ", p.sem[n * p.d_model + d], " now");
    }
    return "";
}

}  // namespace

bool Reproduction::identical() const {
    if (!inputs_changed.empty()) return false;
    for (const ItemCheck& i : items)
        if (!i.difference.empty()) return false;
    return true;
}

Reproduction reproduce_cache(const std::string& path, const CacheReproduceParams& params) {
    const ProjectionCache cache(path);
    Reproduction out;
    std::string folder = params.model;
    if (folder.empty()) {
        const auto it = cache.metadata().find("model_folder");
        if (it == cache.metadata().end())
            fail(path, ": records no model folder (made before interp recorded it): give the checkpoint with --model DIR");
        folder = it->second;
    }
    const model::Checkpoint ck(folder);
    if (ck.fingerprint() != cache.fingerprint())
        out.inputs_changed.push_back(cat("model: the cache was made from ", cache.fingerprint(), "; ", folder, " is ", ck.fingerprint()));
    if (ck.config().d_ff != cache.d_ff() || ck.config().n_layers < cache.layer_end())
        fail(path, ": ", folder, " has ", ck.config().n_layers, " layers of ", ck.config().d_ff, " neurons; the cache holds layers ",
             cache.layer_begin(), "-", cache.layer_end() - 1, " of ", cache.d_ff());
    ProjectionOptions options = cache_options(cache, out.inputs_changed);
    options.threads = params.threads;
    options.keep_sem = cache.has_sem();
    const int64_t begin = params.layer_begin < 0 ? cache.layer_begin() : params.layer_begin;
    const int64_t end = params.layer_begin < 0 ? begin + 1 : params.layer_end;
    if (begin < cache.layer_begin() || end > cache.layer_end() || begin >= end)
        fail("--layers: the cache holds layers ", cache.layer_begin(), "-", cache.layer_end() - 1);
    for (int64_t layer = begin; layer < end; ++layer) {
        const LayerProjection p = project_layer(ck, layer, options);
        ItemCheck check{cat("layer ", layer), ""};
        for (int64_t n = 0; n < cache.d_ff() && check.difference.empty(); ++n)
            if (std::string d = row_difference(cache, (layer - cache.layer_begin()) * cache.d_ff() + n, p, n); !d.empty())
                check.difference = cat("neuron ", n, ": ", d);
        out.items.push_back(std::move(check));
    }
    return out;
}

Reproduction reproduce_candidates(const std::string& path, int threads) {
    const Json recorded = json_read_file_ordered(path);
    const Candidates c = candidates_from_json(recorded, path);
    if (c.model.dir.empty() || c.cache.path.empty()) fail(path, ": records no model folder or cache path; match again by hand");
    Reproduction out;
    const model::Checkpoint ck(c.model.dir);
    if (ck.fingerprint() != c.model.fingerprint)
        out.inputs_changed.push_back(cat("model: the candidates were matched on ", c.model.fingerprint, "; ", c.model.dir, " is ", ck.fingerprint()));
    const ProjectionCache cache(c.cache.path);
    // The concept as it was given: its file, the shipped one, or the words of --tokens.
    Concept subject;
    if (c.subject.source == "--tokens") {
        std::string words;
        for (const std::string& w : c.subject.words) words += (words.empty() ? "" : ",") + w;
        subject = concept_from_words(words);
    } else if (!c.subject.source.empty() && fs::is_regular_file(c.subject.source)) {
        subject = concept_load(c.subject.source);
    } else {
        fail(path, ": the concept's file '", c.subject.source, "' is not there now");
    }
    MatchParams params;
    params.k = c.parameters.k;
    params.token_cosine = c.parameters.token_cosine;
    params.keep_purity = c.parameters.keep_purity;
    params.keep_cosine = c.parameters.keep_cosine;
    params.threads = threads;
    const auto choice = c.parameters.search == "index" ? embeddings::SearchChoice::index : embeddings::SearchChoice::exact;
    const auto search = search_open(choice, cache, ck, threads);
    const Candidates again = candidates_of(match_concept(cache, ck, *search, subject, params), ck, cache);
    out.items.push_back({"candidates", json_first_difference(result_of(recorded), result_of(candidates_to_json(again)))});
    return out;
}

Reproduction reproduce_set(const std::string& path) {
    const Json recorded = json_read_file_ordered(path);
    const NeuronSet s = neuron_set_from_json(recorded, path);
    if (s.candidates_path.empty() || !fs::is_regular_file(s.candidates_path))
        fail(path, ": the candidates it was filtered from ('", s.candidates_path, "') are not there now");
    const Candidates c = candidates_read(s.candidates_path);
    Reproduction out;
    if (c.model.fingerprint != s.model.fingerprint)
        out.inputs_changed.push_back(cat("candidates: ", s.candidates_path, " are of ", c.model.fingerprint, ", the set of ", s.model.fingerprint));
    FilterParams params;
    params.keep = s.keep;
    params.automatic = s.automatic;
    params.decisions_path = s.decisions_path;
    NeuronSet again;
    try {
        again = filter_candidates(c, s.candidates_path, s.manual_decisions, params);
    } catch (const Error& e) {
        if (!s.neurons.empty()) throw;
        // A set of no neurons, which filter wrote before it refused to: the difference is that refusal.
        out.items.push_back({"set", cat("neurons: the file's set has none, and filter now writes no empty set (", e.what(), ")")});
        return out;
    }
    out.items.push_back({"set", json_first_difference(result_of(recorded), result_of(neuron_set_to_json(again)))});
    return out;
}

}  // namespace interp
