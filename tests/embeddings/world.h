// Small synthetic worlds for the embeddings tests: V random token embeddings of dimension d and
// N rows mixing k of them, either with random weights or clustered around 20 anchor tokens (70%
// of each row's mass on its anchor), as trained models' neurons cluster around token directions.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "embeddings/mixture-search.h"

namespace test {

struct World {
    int64_t V, d, N, k;
    std::vector<float> embed, probs, norms;
    std::vector<int32_t> ids;

    World(int64_t V_, int64_t d_, int64_t N_, int64_t k_, bool clustered, uint64_t seed) : V(V_), d(d_), N(N_), k(k_) {
        std::mt19937_64 rng(seed);
        std::normal_distribution<float> g;
        embed.resize(V * d);
        for (auto& x : embed) x = g(rng);
        ids.resize(N * k);
        probs.resize(N * k);
        norms.resize(N);
        for (int64_t n = 0; n < N; ++n)
            for (int64_t j = 0; j < k; ++j) {
                const bool anchor = clustered && j == 0;
                ids[n * k + j] = static_cast<int32_t>(rng() % (anchor ? 20 : V));
                probs[n * k + j] = clustered ? (anchor ? 0.7f : 0.3f / (k - 1))
                                             : std::uniform_real_distribution<float>(0.01f, 1.0f)(rng);
            }
        for (int64_t n = 0; n < N; ++n) {
            const std::vector<float> sem = materialise(n);
            double n2 = 0;
            for (float x : sem) n2 += double(x) * x;
            norms[n] = static_cast<float>(std::sqrt(n2));
        }
    }
    interp::embeddings::TokenEmbeddings tokens() const {
        return {reinterpret_cast<const uint8_t*>(embed.data()), interp::DType::F32, V, d};
    }
    interp::embeddings::MixtureRows rows() const { return {N, k, ids.data(), probs.data(), norms.data()}; }
    // sem of row n, computed the plain way.
    std::vector<float> materialise(int64_t n) const {
        std::vector<float> sem(d, 0.0f);
        for (int64_t j = 0; j < k; ++j)
            for (int64_t x = 0; x < d; ++x) sem[x] += probs[n * k + j] * embed[ids[n * k + j] * d + x];
        return sem;
    }
};

}  // namespace test
