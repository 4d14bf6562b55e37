#include "embeddings/mixture-search.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include <doctest/doctest.h>

#include "embeddings/world.h"

using namespace interp;
using namespace interp::embeddings;

namespace {

double cosine(const std::vector<float>& a, const float* b, int64_t d) {
    double ab = 0, aa = 0, bb = 0;
    for (int64_t i = 0; i < d; ++i) ab += double(a[i]) * b[i], aa += double(a[i]) * a[i], bb += double(b[i]) * b[i];
    return ab / std::sqrt(aa * bb);
}

}  // namespace

TEST_CASE("mixture search: cosines from the mixture equal cosines of the materialised embeddings") {
    const test::World w(300, 24, 500, 6, false, 1);
    const float* q = w.embed.data() + 17 * w.d;  // token 17 as the query
    std::vector<float> scores(w.V), cos(w.N);
    for (int64_t t = 0; t < w.V; ++t) {
        double s = 0, qq = 0;
        for (int64_t x = 0; x < w.d; ++x) s += double(w.embed[t * w.d + x]) * q[x], qq += double(q[x]) * q[x];
        scores[t] = static_cast<float>(s / std::sqrt(qq));
    }
    mixture_cosines(w.rows(), scores.data(), cos.data(), 2);
    std::vector<double> reference(w.N);
    for (int64_t n = 0; n < w.N; ++n) {
        reference[n] = cosine(w.materialise(n), q, w.d);
        REQUIRE(cos[n] == doctest::Approx(reference[n]).epsilon(1e-5));
    }
    std::sort(reference.begin(), reference.end(), std::greater<>());

    // exact_search agrees with sorting the reference cosines; rerank_exact of all rows is the same.
    const auto hits = exact_search(w.rows(), w.tokens(), q, 10, 2);
    std::vector<int64_t> all(w.N);
    for (int64_t n = 0; n < w.N; ++n) all[n] = n;
    const auto reranked = rerank_exact(w.rows(), w.tokens(), q, all, 10);
    REQUIRE(hits.size() == 10);
    for (size_t i = 0; i < hits.size(); ++i) {
        CHECK(hits[i].row == reranked[i].row);
        CHECK(hits[i].score == doctest::Approx(cosine(w.materialise(hits[i].row), q, w.d)).epsilon(1e-5));
        CHECK(hits[i].score == doctest::Approx(reference[i]).epsilon(1e-5));  // no better row left out
        if (i) CHECK(hits[i - 1].score >= hits[i].score);
    }
}

TEST_CASE("mixture search: top_hits keeps the k best, ties to the lower row") {
    const float s[] = {0.5f, 0.9f, 0.5f, -1.0f, 0.9f, 0.1f};
    const auto h = top_hits(s, 6, 3);
    REQUIRE(h.size() == 3);
    CHECK(h[0].row == 1);
    CHECK(h[1].row == 4);
    CHECK(h[2].row == 0);
    CHECK(top_hits(s, 6, 10).size() == 6);
}
