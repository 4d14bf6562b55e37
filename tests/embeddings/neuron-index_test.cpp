#include "embeddings/neuron-index.h"

#include <random>

#include <doctest/doctest.h>

#include "embeddings/world.h"
#include "helpers.h"

using namespace interp;
using namespace interp::embeddings;

namespace {

using Clustered = test::World;

double recall(const NeuronIndex& idx, const Clustered& c, int64_t candidates) {
    double total = 0;
    std::vector<float> q(c.d);
    for (int64_t i = 0; i < 100; ++i) {
        mixture_vector(c.rows(), c.tokens(), (i * 37) % c.N, q.data());
        const auto exact = exact_search(c.rows(), c.tokens(), q.data(), 5, 2);
        const auto approx = idx.search(c.rows(), token_mixture_of_row(c.rows(), (i * 37) % c.N), 5, candidates);
        int found = 0;
        for (const auto& h : exact)
            for (const auto& a : approx) found += a.row == h.row;
        total += found / 5.0 / 100;
    }
    return total;
}

}  // namespace

TEST_CASE("neuron index: recall against exact search, saved and loaded, stale and damaged files refused") {
    const Clustered c(400, 64, 3000, 8, true, 3);
    NeuronIndexParams p;
    p.sketch_dim = 32;
    const NeuronIndex idx = NeuronIndex::build(c.rows(), c.tokens(), p, 2);
    CHECK(idx.size() == c.N);
    const double r = recall(idx, c, 64);
    MESSAGE("recall@5 with 64 graph candidates: ", r);
    CHECK(r >= 0.99);

    test::TempDir dir;
    const std::string prefix = (dir / "cache.index").string();
    idx.save(prefix, "model=a cache=b");
    const NeuronIndex loaded = NeuronIndex::load(prefix, "model=a cache=b");
    const TokenMixture q{{5}, {1.0f}};
    const auto x = idx.search(c.rows(), q, 5), y = loaded.search(c.rows(), q, 5);
    REQUIRE(x.size() == y.size());
    for (size_t i = 0; i < x.size(); ++i) CHECK(x[i].row == y[i].row);

    CHECK(test::error_of([&] { NeuronIndex::load(prefix, "model=a cache=other"); })
              .find("cache.index.json: stale: built for another cache or model") != std::string::npos);
    std::string graph = test::read_file(prefix + ".hnsw");
    graph[graph.size() / 2] ^= 0x55;
    test::write_file(prefix + ".hnsw", graph);
    CHECK(test::error_of([&] { NeuronIndex::load(prefix, "model=a cache=b"); }).find("cache.index.hnsw: damaged") !=
          std::string::npos);
    CHECK(test::error_of([&] { NeuronIndex::load((dir / "none").string(), "x"); })
              .find("none.json: no index here") != std::string::npos);
}
