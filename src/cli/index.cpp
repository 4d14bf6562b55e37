// interp index build | recall | query: the approximate neuron index beside a projection cache
// (embeddings/neuron-index.h), its recall against exact search, and nearest-neuron queries.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "embeddings/neuron-index.h"
#include "embeddings/recall.h"
#include "interp/match.h"
#include "src/cli/args.h"
#include "src/cli/commands.h"
#include "src/cli/table.h"
#include "src/core/error.h"
#include "src/core/progress.h"
#include "src/core/threads.h"
#include "src/dist/cluster.h"

namespace interp::cli {

namespace {

using Clock = std::chrono::steady_clock;

struct Common {
    std::string cache, model;
    int threads = 0;
};

void add_common(CLI::App* cmd, Common& c, const std::string& threads_help = "Threads (default: every core)") {
    cmd->add_option("--cache", c.cache, "Projection cache (the index lives beside it as CACHE.index.hnsw/.json/.tokens.safetensors)")->required();
    cmd->add_option("--model", c.model, "The checkpoint the cache was computed from")->required();
    cmd->add_option("--threads", c.threads, threads_help)->check(non_negative());
}

// The checkpoint and its cache, checked to belong together.
struct Opened {
    model::Checkpoint ck;
    ProjectionCache cache;
    explicit Opened(const Common& c) : ck(c.model), cache(c.cache) { cache.check_model(ck); }
    std::string index_prefix() const { return cache.path() + ".index"; }
};

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::string top_tokens_text(const ProjectionCache& cache, const model::Tokenizer& tok, int64_t row) {
    std::string s;
    for (int64_t j = 0; j < std::min<int64_t>(5, cache.k()); ++j) {
        char p[16];
        std::snprintf(p, sizeof p, " %.2f", cache.topk_prob(row, j));
        s += (j ? "  " : "") + visible_piece(tok.piece(cache.topk_id(row, j))) + p;
    }
    return s;
}

// ---- index build ----

struct BuildOptions {
    Common common;
    embeddings::NeuronIndexParams params;
};

// Every rank opens the cache and the checkpoint and shares the token tables' work; rank 0 builds
// the graph and writes the files (NeuronIndex::build).
void build_run(const BuildOptions& o) {
    std::optional<Opened> opened;
    dist::collective([&] { opened.emplace(o.common); });
    const Opened& x = *opened;
    const auto start = Clock::now();
    embeddings::NeuronIndex idx = [&] {
        Progress progress("index", x.cache.rows(), "neurons", 1.0, !dist::is_root());
        return embeddings::NeuronIndex::build(x.cache.mixture(), token_embeddings(x.ck), o.params, thread_count(o.common.threads),
                                  [&](int64_t n) { progress.advance(n); });
    }();
    if (!dist::is_root()) return;
    const std::string prefix = x.index_prefix();
    idx.save(prefix, x.cache.identity());
    std::printf("index of %lld neurons (sketch %lld dims, M %lld) built in %.1f s: %s.hnsw (%.1f MiB), %s.json, %s.tokens.safetensors\n",
                static_cast<long long>(idx.size()), static_cast<long long>(o.params.sketch_dim),
                static_cast<long long>(o.params.M), ms_since(start) / 1000, prefix.c_str(),
                std::filesystem::file_size(prefix + ".hnsw") / double(1 << 20), prefix.c_str(), prefix.c_str());
}

void add_build(CLI::App* index) {
    static BuildOptions o;
    auto* build = index->add_subcommand("build", "Build the index for a cache: CACHE.index.hnsw, CACHE.index.json and CACHE.index.tokens.safetensors");
    add_common(build, o.common,
               "Threads per process (default: every core); the graph comes out the same from run to run only at 1 "
               "(hnswlib's parallel insertion depends on timing)");
    build->add_option("--sketch-dim", o.params.sketch_dim, "Dimensions of the random sketch the graph is built on")->capture_default_str();
    build->add_option("--M", o.params.M, "HNSW links per node")->capture_default_str();
    build->add_option("--ef-construction", o.params.ef_construction, "HNSW build-time beam")->capture_default_str();
    build->footer("\nUnder mpirun or srun the sketches, Gram matrix and posting lists are computed in blocks across the ranks\n"
                  "(each reads --cache and --model at the same paths); rank 0 builds the graph and writes the files. They\n"
                  "are the bytes one process writes at the same --threads: the token tables for any --threads, the graph\n"
                  "at --threads 1 (with more threads it differs from run to run, even in one process).");
    build->callback([] { build_run(o); });
}

// ---- index recall ----

struct RecallOptions {
    Common common;
    int64_t queries = 100, k = 5, candidates = 64;
    uint64_t seed = 1;
};

void recall_run(const RecallOptions& o) {
    const Opened x(o.common);
    const embeddings::MixtureRows m = x.cache.mixture();
    const auto exact = embeddings::exact_neuron_search(m, token_embeddings(x.ck), thread_count(o.common.threads));
    auto loaded = std::make_shared<const embeddings::NeuronIndex>(embeddings::NeuronIndex::load(x.index_prefix(), x.cache.identity()));
    const auto index = embeddings::index_neuron_search(std::move(loaded), m, o.candidates);
    const int64_t pieces = x.ck.tokenizer().available() ? x.ck.tokenizer().size() : x.ck.embed_tokens().rows();
    std::vector<std::vector<std::string>> table = {
        {"queries", "count", "recall@k mean", "recall@k worst", "index ms p50", "index ms p95", "exact ms p50"}};
    const auto number = [](const char* format, double v) {
        char buf[32];
        std::snprintf(buf, sizeof buf, format, v);
        return std::string(buf);
    };
    const std::pair<const char*, std::vector<embeddings::TokenMixture>> kinds[] = {
        {"tokens", embeddings::sample_token_queries(o.queries, pieces, o.seed)}, {"neurons", embeddings::sample_row_queries(m, o.queries, o.seed + 1)}};
    for (const auto& [kind, queries] : kinds) {
        const embeddings::Answers truth = embeddings::answers_of(*exact, queries, o.k), found = embeddings::answers_of(*index, queries, o.k);
        const embeddings::Recall r = embeddings::recall_of(found, truth);
        table.push_back({kind, cat(o.queries), number("%.4f", r.mean), number("%.2f", r.min), number("%.3f", embeddings::percentile(found.ms, 0.5)),
                         number("%.3f", embeddings::percentile(found.ms, 0.95)), number("%.2f", embeddings::percentile(truth.ms, 0.5))});
    }
    print_aligned(table);
    std::printf("(k %lld; %lld graph candidates plus posting lists, scored exactly)\n", static_cast<long long>(o.k),
                static_cast<long long>(o.candidates));
}

void add_recall(CLI::App* index) {
    static RecallOptions o;
    auto* recall = index->add_subcommand("recall", "Measure the index against exact search: recall@k and time per query");
    add_common(recall, o.common);
    recall->add_option("--queries", o.queries, "Queries of each kind (random tokens, random neurons)")->capture_default_str()->check(positive());
    recall->add_option("--k", o.k, "Neighbours compared")->capture_default_str()->check(positive());
    recall->add_option("--candidates", o.candidates, "Neighbours taken from the graph (besides the posting lists)")->capture_default_str();
    recall->add_option("--seed", o.seed, "Seed of the query sample")->capture_default_str();
    recall->callback([] { recall_run(o); });
}

// ---- index query ----

struct QueryOptions {
    Common common;
    std::string token, neuron;
    int64_t k = 10;
    bool exact = false;
};

// The query a --token word or a --neuron LAYER:NEURON names.
embeddings::TokenMixture query_of(const QueryOptions& o, const Opened& x) {
    if (!o.token.empty()) return query_mixture(concept_queries(concept_from_words(o.token), x.ck).front());
    if (o.neuron.empty()) usage_fail("--token", "give --token WORD or --neuron LAYER:NEURON");
    const auto [layer, neuron] = parse_neuron("--neuron", o.neuron);
    const ProjectionCache& cache = x.cache;
    if (layer < cache.layer_begin() || layer >= cache.layer_end() || neuron < 0 || neuron >= cache.d_ff())
        fail("--neuron: ", o.neuron, " is not in the cache (layers ", cache.layer_begin(), "-", cache.layer_end() - 1, ", ",
             cache.d_ff(), " neurons each)");
    return embeddings::token_mixture_of_row(cache.mixture(), (layer - cache.layer_begin()) * cache.d_ff() + neuron);
}

void query_run(const QueryOptions& o) {
    const Opened x(o.common);
    const embeddings::TokenMixture q = query_of(o, x);
    const auto start = Clock::now();
    const auto search = search_open(o.exact ? embeddings::SearchChoice::exact : embeddings::SearchChoice::index, x.cache, x.ck, o.common.threads);
    const auto hits = search->nearest(q, o.k);
    const double ms = ms_since(start);
    std::printf("%4s %5s %7s %7s  %s\n", "rank", "layer", "neuron", "cosine", "top tokens (probability)");
    int rank = 0;
    for (const auto& h : hits)
        std::printf("%4d %5lld %7lld %7.3f  %s\n", ++rank, static_cast<long long>(x.cache.layer_begin() + h.row / x.cache.d_ff()),
                    static_cast<long long>(h.row % x.cache.d_ff()), h.score,
                    top_tokens_text(x.cache, x.ck.tokenizer(), h.row).c_str());
    std::printf("(%s search, %.1f ms including loading)\n", search->kind(), ms);
}

void add_query(CLI::App* index) {
    static QueryOptions o;
    auto* query = index->add_subcommand("query", "Nearest neurons to a token or to another neuron");
    add_common(query, o.common);
    auto* token = query->add_option("--token", o.token, "A word (its token embedding is the query)");
    query->add_option("--neuron", o.neuron, "LAYER:NEURON (its semantic embedding is the query)")->excludes(token);
    query->add_option("--k", o.k, "Neighbours")->capture_default_str()->check(positive());
    query->add_flag("--exact", o.exact, "Exact search instead of the index");
    query->callback([] { query_run(o); });
}

}  // namespace

void add_index_command(CLI::App& app) {
    auto* index = app.add_subcommand("index", "Approximate nearest-neuron index (hnswlib) beside a projection cache");
    index->require_subcommand(1);
    add_build(index);
    add_recall(index);
    add_query(index);
}

}  // namespace interp::cli
