// The recall evaluation behind `interp index recall` and bench/search: exact search agrees with
// itself, the index on clustered rows agrees with exact search nearly always, and recall counts
// exactly the shared rows.
#include "embeddings/recall.h"

#include <doctest/doctest.h>

#include "embeddings/neuron-index.h"
#include "embeddings/world.h"

using namespace interp;
using namespace interp::embeddings;

TEST_CASE("recall: exact against exact is 1 — the index on clustered rows is above 0.9 — partial overlaps count per hit") {
    const test::World w(400, 64, 3000, 8, true, 5);
    const auto exact = exact_neuron_search(w.rows(), w.tokens(), 2);
    std::vector<TokenMixture> queries = sample_token_queries(30, w.V, 1);
    for (auto& q : sample_row_queries(w.rows(), 30, 2)) queries.push_back(std::move(q));
    REQUIRE(queries.size() == 60);
    CHECK(queries[0].ids.size() == 1);
    CHECK(queries[30].ids.size() == 8);
    const Answers truth = answers_of(*exact, queries, 5);
    REQUIRE(truth.hits.size() == 60);
    REQUIRE(truth.ms.size() == 60);
    const Recall self = recall_of(answers_of(*exact, queries, 5), truth);
    CHECK(self.mean == 1.0);
    CHECK(self.min == 1.0);

    NeuronIndexParams p;
    p.sketch_dim = 32;
    const auto index = index_neuron_search(std::make_shared<const NeuronIndex>(NeuronIndex::build(w.rows(), w.tokens(), p, 2)),
                                           w.rows(), 64);
    CHECK(std::string(index->kind()) == "index");
    const Recall r = recall_of(answers_of(*index, queries, 5), truth);
    CHECK(r.mean > 0.9);
    CHECK(r.min <= r.mean);

    // One query whose reference is rows {1, 2, 3, 4} and whose answer holds 2 and 4 of them: 0.5.
    Answers ref, got;
    ref.hits = {{{1, 0}, {2, 0}, {3, 0}, {4, 0}}, {}};
    got.hits = {{{2, 0}, {9, 0}, {4, 0}, {8, 0}}, {{5, 0}}};
    const Recall half = recall_of(got, ref);
    CHECK(half.min == 0.5);
    CHECK(half.mean == doctest::Approx(0.75));  // the second query has no reference hit: 1
    CHECK(percentile({3, 1, 2}, 0.5) == 2);
    CHECK(percentile({}, 0.5) == 0);
}
