// interp index build | recall | query: the approximate neuron index beside a projection cache
// (embeddings/neuron-index.h), its recall against exact search, and nearest-neuron queries.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/table.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/threads.h"
#include "embeddings/neuron-index.h"
#include "interp/match.h"

namespace interp::cli {

namespace {

using Clock = std::chrono::steady_clock;

struct Common {
    std::string cache, model;
    int threads = 0;
};

void add_common(CLI::App* cmd, Common& c) {
    cmd->add_option("--cache", c.cache, "Projection cache (the index lives beside it as CACHE.index.hnsw/.json)")->required();
    cmd->add_option("--model", c.model, "The checkpoint the cache was computed from")->required();
    cmd->add_option("--threads", c.threads, "Threads (default: every core)");
}

// The checkpoint and its cache, checked to belong together, and their views for the search code.
struct Opened {
    Checkpoint ck;
    ProjectionCache cache;
    TokenEmbeddings e;
    MixtureRows m;
    explicit Opened(const Common& c) : ck(c.model), cache(c.cache) {
        cache.check_model(ck);
        e = token_embeddings(ck);
        m = cache.mixture();
    }
};

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

double percentile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

std::string top_tokens_text(const ProjectionCache& cache, const Tokenizer& tok, int64_t row) {
    std::string s;
    for (int64_t j = 0; j < std::min<int64_t>(5, cache.k()); ++j) {
        char p[16];
        std::snprintf(p, sizeof p, " %.2f", cache.topk_prob(row, j));
        s += (j ? "  " : "") + visible_piece(tok.piece(cache.topk_id(row, j))) + p;
    }
    return s;
}

}  // namespace

void add_index_command(CLI::App& app) {
    auto* index = app.add_subcommand("index", "Approximate nearest-neuron index (hnswlib) beside a projection cache");
    index->require_subcommand(1);

    static Common build_opts;
    static NeuronIndexParams params;
    auto* build = index->add_subcommand("build", "Build the index for a cache: CACHE.index.hnsw and CACHE.index.json");
    add_common(build, build_opts);
    build->add_option("--sketch-dim", params.sketch_dim, "Dimensions of the random sketch the graph is built on")->capture_default_str();
    build->add_option("--M", params.M, "HNSW links per node")->capture_default_str();
    build->add_option("--ef-construction", params.ef_construction, "HNSW build-time beam")->capture_default_str();
    build->callback([] {
        Checkpoint ck(build_opts.model);
        ProjectionCache cache(build_opts.cache);
        cache.check_model(ck);
        const auto start = Clock::now();
        NeuronIndex idx = [&] {
            Progress progress("index", cache.rows(), "neurons");
            return NeuronIndex::build(cache.mixture(), token_embeddings(ck), params, thread_count(build_opts.threads),
                                      [&](int64_t n) { progress.advance(n); });
        }();
        const std::string prefix = build_opts.cache + ".index";
        idx.save(prefix, cache.identity());
        std::printf("index of %lld neurons (sketch %lld dims, M %lld) built in %.1f s: %s.hnsw (%.1f MiB), %s.json\n",
                    static_cast<long long>(idx.size()), static_cast<long long>(params.sketch_dim),
                    static_cast<long long>(params.M), ms_since(start) / 1000, prefix.c_str(),
                    std::filesystem::file_size(prefix + ".hnsw") / double(1 << 20), prefix.c_str());
    });

    struct RecallOptions {
        Common common;
        int64_t queries = 100, k = 5, candidates = 64;
        uint64_t seed = 1;
    };
    static RecallOptions ro;
    auto* recall = index->add_subcommand("recall", "Measure the index against exact search: recall@k and time per query");
    add_common(recall, ro.common);
    recall->add_option("--queries", ro.queries, "Queries of each kind (random tokens, random neurons)")->capture_default_str();
    recall->add_option("--k", ro.k, "Neighbours compared")->capture_default_str();
    recall->add_option("--candidates", ro.candidates, "Neighbours taken from the graph (besides the posting lists)")->capture_default_str();
    recall->add_option("--seed", ro.seed, "Seed of the query sample")->capture_default_str();
    recall->callback([] {
        const Opened o(ro.common);
        const auto& [ck, cache, e, m] = o;
        const NeuronIndex idx = NeuronIndex::load(ro.common.cache + ".index", cache.identity());
        const int threads = thread_count(ro.common.threads);
        std::mt19937_64 rng(ro.seed);
        const int64_t pieces = ck.tokenizer().available() ? ck.tokenizer().size() : e.rows;
        std::printf("%-8s %8s %10s %10s %12s %12s %12s\n", "queries", "count", "recall@k", "min", "index ms p50",
                    "index ms p95", "exact ms p50");
        for (const char* kind : {"tokens", "neurons"}) {
            std::vector<double> index_ms, exact_ms, recalls;
            std::vector<float> q(e.dim);
            for (int64_t i = 0; i < ro.queries; ++i) {
                TokenMixture mix;
                if (kind[0] == 't') {
                    const int64_t t = std::uniform_int_distribution<int64_t>(0, pieces - 1)(rng);
                    e.row(t, q.data());
                    mix = {{static_cast<int32_t>(t)}, {1.0f}};
                } else {
                    const int64_t row = std::uniform_int_distribution<int64_t>(0, m.rows - 1)(rng);
                    mixture_vector(m, e, row, q.data());
                    mix = token_mixture_of_row(m, row);
                }
                auto t0 = Clock::now();
                const auto exact = exact_search(m, e, q.data(), ro.k, threads);
                exact_ms.push_back(ms_since(t0));
                t0 = Clock::now();
                const auto approx = idx.search(m, mix, ro.k, ro.candidates);
                index_ms.push_back(ms_since(t0));
                int found = 0;
                for (const auto& h : exact)
                    found += std::any_of(approx.begin(), approx.end(), [&](const Hit& a) { return a.row == h.row; });
                recalls.push_back(exact.empty() ? 1.0 : double(found) / exact.size());
            }
            double mean = 0;
            for (double r : recalls) mean += r / recalls.size();
            std::printf("%-8s %8lld %10.4f %10.2f %12.3f %12.3f %12.2f\n", kind, static_cast<long long>(ro.queries), mean,
                        *std::min_element(recalls.begin(), recalls.end()), percentile(index_ms, 0.5),
                        percentile(index_ms, 0.95), percentile(exact_ms, 0.5));
        }
        std::printf("(k %lld; %lld graph candidates plus posting lists, scored exactly)\n", static_cast<long long>(ro.k),
                    static_cast<long long>(ro.candidates));
    });

    struct QueryOptions {
        Common common;
        std::string token, neuron;
        int64_t k = 10;
        bool exact = false;
    };
    static QueryOptions qo;
    auto* query = index->add_subcommand("query", "Nearest neurons to a token or to another neuron");
    add_common(query, qo.common);
    auto* token = query->add_option("--token", qo.token, "A word (its token embedding is the query)");
    query->add_option("--neuron", qo.neuron, "LAYER:NEURON (its semantic embedding is the query)")->excludes(token);
    query->add_option("--k", qo.k, "Neighbours")->capture_default_str();
    query->add_flag("--exact", qo.exact, "Exact search instead of the index");
    query->callback([] {
        const Opened o(qo.common);
        const auto& [ck, cache, e, m] = o;
        std::vector<float> q(e.dim);
        TokenMixture mix;
        if (!qo.token.empty()) {
            const auto queries = concept_queries(concept_from_words(qo.token), ck);
            q = queries.front().embedding;
            for (int64_t id : queries.front().ids) mix.ids.push_back(static_cast<int32_t>(id));
            mix.weights.assign(mix.ids.size(), 1.0f / mix.ids.size());
        } else if (!qo.neuron.empty()) {
            const auto [layer, neuron] = parse_neuron("--neuron", qo.neuron);
            const int64_t row = (layer - cache.layer_begin()) * cache.d_ff() + neuron;
            if (layer < cache.layer_begin() || layer >= cache.layer_end() || neuron < 0 || neuron >= cache.d_ff())
                fail("--neuron: ", qo.neuron, " is not in the cache (layers ", cache.layer_begin(), "-",
                     cache.layer_end() - 1, ", ", cache.d_ff(), " neurons each)");
            mixture_vector(m, e, row, q.data());
            mix = token_mixture_of_row(m, row);
        } else {
            fail("index query: give --token WORD or --neuron LAYER:NEURON");
        }
        const auto start = Clock::now();
        const auto hits = qo.exact ? exact_search(m, e, q.data(), qo.k, thread_count(qo.common.threads))
                                   : NeuronIndex::load(qo.common.cache + ".index", cache.identity()).search(m, mix, qo.k);
        const double ms = ms_since(start);
        std::printf("%4s %5s %7s %7s  %s\n", "rank", "layer", "neuron", "cosine", "top tokens (probability)");
        int rank = 0;
        for (const auto& h : hits)
            std::printf("%4d %5lld %7lld %7.3f  %s\n", ++rank, static_cast<long long>(cache.layer_begin() + h.row / cache.d_ff()),
                        static_cast<long long>(h.row % cache.d_ff()), h.score,
                        top_tokens_text(cache, ck.tokenizer(), h.row).c_str());
        std::printf("(%s search, %.1f ms including loading)\n", qo.exact ? "exact" : "index", ms);
    });
}

}  // namespace interp::cli
