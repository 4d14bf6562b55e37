// bench/search: concept matching's search on 7B-shaped caches (352,256 neurons = 32 x 11008,
// k = 20, OpenVLA-7B's 32064 x 4096 bf16 embeddings): exact search for the six motion queries
// against the memory floor (the embedding matrix read once per query at measured bandwidth), and
// the hnswlib index: build time, recall@5 against exact after re-ranking, and time per query.
// Two caches, both generated here: "structured" (each neuron drawn around one of 300 anchor
// tokens, as trained models' neurons cluster around token directions) and "random" (uniform
// random top tokens, the worst case). Not a test: it prints and asserts nothing.
//
//   build/bench/search [MODEL_DIR] [--queries N]   (default model: build/bench-models/openvla-7b-2)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "embeddings/mixture-search.h"
#include "embeddings/neuron-index.h"
#include "embeddings/recall.h"
#include "interp/match.h"
#include "src/core/threads.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::model;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

struct Cache {
    int64_t rows = 0, k = 20;
    std::vector<int32_t> ids;
    std::vector<float> probs, norms;
    embeddings::MixtureRows view() const { return {rows, k, ids.data(), probs.data(), norms.data()}; }
};

// Rows of k tokens with weights; structured rows put 30-90% of their mass on an anchor token and
// draw half of the rest from that anchor's 40 companion tokens.
Cache make_cache(int64_t rows, const embeddings::TokenEmbeddings& e, bool structured, uint64_t seed) {
    Cache c;
    c.rows = rows;
    c.ids.resize(rows * c.k);
    c.probs.resize(rows * c.k);
    c.norms.resize(rows);
    std::mt19937_64 rng(seed);
    const int anchors = 300, companions = 40;
    std::vector<int32_t> anchor_ids(anchors), companion_ids(anchors * companions);
    std::uniform_int_distribution<int32_t> token(0, static_cast<int32_t>(e.rows - 1));
    for (auto& a : anchor_ids) a = token(rng);
    for (auto& t : companion_ids) t = token(rng);
    for (int64_t n = 0; n < rows; ++n) {
        int32_t* ids = &c.ids[n * c.k];
        float* p = &c.probs[n * c.k];
        std::vector<double> w(c.k);
        const int a = static_cast<int>(rng() % anchors);
        for (int64_t j = 0; j < c.k; ++j) {
            w[j] = -std::log(std::uniform_real_distribution<double>(1e-9, 1.0)(rng));  // Dirichlet(1) weights
            ids[j] = structured && j % 2 == 1 ? companion_ids[a * companions + rng() % companions] : token(rng);
        }
        double total = 0;
        for (double x : w) total += x;
        const double anchor_mass = structured ? std::uniform_real_distribution<double>(0.3, 0.9)(rng) : 0.0;
        if (structured) ids[0] = anchor_ids[a];
        for (int64_t j = 0; j < c.k; ++j)
            p[j] = static_cast<float>((j == 0 ? anchor_mass : 0.0) + (1 - anchor_mass) * w[j] / total);
    }
    // |sem_n|, exactly: materialise each row's sem once.
    parallel_for(rows, 256, thread_count(0), [&](int64_t b, int64_t end) {
        std::vector<float> sem(e.dim);
        const embeddings::MixtureRows m = c.view();
        for (int64_t n = b; n < end; ++n) {
            embeddings::mixture_vector(m, e, n, sem.data());
            double n2 = 0;
            for (float x : sem) n2 += double(x) * x;
            c.norms[n] = static_cast<float>(std::sqrt(n2));
        }
    });
    return c;
}

}  // namespace

int main(int argc, char** argv) {
    std::string dir = "build/bench-models/openvla-7b-2";
    int64_t queries = 200;
    CLI::App app("bench/search: exact and index neuron search on 7B-shaped caches, against memory bandwidth");
    app.add_option("MODEL_DIR", dir, "Checkpoint whose embeddings the queries use")->capture_default_str();
    app.add_option("--queries", queries, "Queries timed")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    Checkpoint ck(dir);
    const embeddings::TokenEmbeddings e = token_embeddings(ck);
    const int64_t rows = 32 * 11008;
    const int threads = thread_count(0);

    // Memory floor: one read of the embedding matrix per exact query, at the bandwidth measured here.
    const size_t bytes = e.rows * e.dim * dtype_size(e.dtype);
    std::unique_ptr<uint8_t[]> a(new uint8_t[bytes]), b(new uint8_t[bytes]);
    std::memset(a.get(), 1, bytes);
    std::memset(b.get(), 0, bytes);
    auto t0 = Clock::now();
    std::memcpy(b.get(), a.get(), bytes);
    const double copy_ms = ms_since(t0);
    const double read_gbs = 2.0 * bytes / (copy_ms / 1e3) / 1e9;  // memcpy reads and writes
    a.reset();
    b.reset();

    std::vector<std::vector<float>> motion;
    for (const char* w : {"up", "down", "left", "right", "forward", "backward"}) {
        auto id = ck.tokenizer().find_word(w);
        std::vector<float> q(e.dim);
        e.row(id ? *id : 0, q.data());
        motion.push_back(q);
    }
    std::printf("search over %lld neurons (k = 20) with %lld x %lld %s token embeddings; memcpy bandwidth %.1f GB/s\n",
                static_cast<long long>(rows), static_cast<long long>(e.rows), static_cast<long long>(e.dim),
                std::string(dtype_name(e.dtype)).c_str(), read_gbs);

    for (bool structured : {true, false}) {
        const char* name = structured ? "structured" : "random";
        t0 = Clock::now();
        const Cache cache = make_cache(rows, e, structured, structured ? 11 : 12);
        const embeddings::MixtureRows m = cache.view();
        std::printf("\n[%s cache] generated in %.1f s\n", name, ms_since(t0) / 1e3);

        t0 = Clock::now();
        std::vector<std::vector<embeddings::Hit>> exact_motion;
        for (const auto& q : motion) exact_motion.push_back(embeddings::exact_search(m, e, q.data(), 5, threads));
        const double exact6 = ms_since(t0);
        const double floor6 = 6 * bytes / (read_gbs * 1e9) * 1e3;
        std::printf("exact search, six motion queries: %.0f ms (memory floor %.0f ms, ratio %.2f)\n", exact6, floor6,
                    exact6 / floor6);

        t0 = Clock::now();
        embeddings::NeuronIndexParams params;
        const auto idx = std::make_shared<const embeddings::NeuronIndex>(embeddings::NeuronIndex::build(m, e, params, threads));
        std::printf("index build (sketch %lld, M %lld, ef_construction %lld): %.1f s\n",
                    static_cast<long long>(params.sketch_dim), static_cast<long long>(params.M),
                    static_cast<long long>(params.ef_construction), ms_since(t0) / 1e3);

        std::vector<embeddings::TokenMixture> qs = embeddings::sample_token_queries(queries / 2, ck.tokenizer().size(), 7);
        for (auto& q : embeddings::sample_row_queries(m, queries - queries / 2, 8)) qs.push_back(std::move(q));
        const embeddings::Answers truth = embeddings::answers_of(*embeddings::exact_neuron_search(m, e, threads), qs, 5);
        std::printf("%-16s %12s %12s %12s %14s\n", "graph candidates", "recall@5", "min recall", "ms p50", "ms p95");
        for (int64_t candidates : {16, 64, 128}) {
            const embeddings::Answers found = embeddings::answers_of(*embeddings::index_neuron_search(idx, m, candidates), qs, 5);
            const embeddings::Recall r = embeddings::recall_of(found, truth);
            std::printf("%-16lld %12.4f %12.2f %12.3f %14.3f\n", static_cast<long long>(candidates), r.mean, r.min,
                        embeddings::percentile(found.ms, 0.5), embeddings::percentile(found.ms, 0.95));
        }
    }
    std::printf("\n(queries: %lld, half single tokens, half neurons' own top tokens; index ms: scoring the query,\n"
                " graph search, posting lists and exact scores of the candidates)\n",
                static_cast<long long>(queries));
    return 0;
}
