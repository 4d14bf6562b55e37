// bench/train: training throughput of the policy network (src/policy) at a plausible policy size
// against its floor, measured in the same run: a training step is matrix products (forward, and
// twice as many in backward), so the floor is the time the very same products take as bare
// OpenBLAS sgemm calls, with OpenBLAS's own threads, shape by shape. The ratio says how much of
// the step goes elsewhere (norms, softmax, rotary, element-wise code, AdamW). Not a test.
//
//   build/bench/train [BATCH [LENGTH]]   (default: 32 sequences of 64 positions)
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <cblas.h>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "src/core/threads.h"
#include "src/policy/optimizer.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::policy;

namespace {

struct Product {
    bool ta, tb;
    int64_t M, N, K, count;
};

// Every matrix product of one training step (forward and backward), as policy/network.cpp runs them.
std::vector<Product> step_products(const NetworkConfig& c, int64_t B, int64_t T) {
    const int64_t R = B * T, d = c.d_model, hd = c.head_dim(), q = c.n_heads * hd, kv = c.n_kv_heads * hd;
    std::vector<Product> p;
    auto linear = [&](int64_t rows, int64_t in, int64_t out, int64_t count, bool input_grad) {
        p.push_back({false, true, rows, out, in, count});                   // forward
        if (input_grad) p.push_back({false, false, rows, in, out, count});  // d input
        p.push_back({true, false, out, in, rows, count});                   // d weight
    };
    const int64_t L = c.n_layers;
    linear(R, d, q, L, true);
    linear(R, d, kv, 2 * L, true);
    linear(R, q, d, L, true);
    linear(R, d, c.d_ff, 2 * L, true);
    linear(R, c.d_ff, d, L, true);
    linear(R, d, c.vocab, 1, true);
    if (c.n_prefix > 0) {
        linear(B * c.n_prefix, c.obs_dim, c.projector_hidden, 1, false);
        linear(B * c.n_prefix, c.projector_hidden, d, 1, true);
    }
    const int64_t heads = L * B * c.n_heads;
    p.push_back({false, true, T, T, hd, heads});      // scores
    p.push_back({false, false, T, hd, T, heads});     // P V
    p.push_back({false, true, T, T, hd, heads});      // dP
    p.push_back({false, false, T, hd, T, heads});     // dQ
    p.push_back({true, false, T, hd, T, 2 * heads});  // dK, dV
    return p;
}

}  // namespace

int main(int argc, char** argv) {
    int64_t B = 32, T = 64;
    CLI::App app("bench/train: a training step of the embedded policy's network, against the sgemm rate");
    app.add_option("BATCH", B, "Sequences per step")->capture_default_str()->check(CLI::PositiveNumber);
    // BOS and the 8 observation slots come first: a sequence needs room for a token after them.
    app.add_option("LENGTH", T, "Positions per sequence (at least 10)")->capture_default_str()->check(CLI::Range(int64_t{10}, int64_t{1} << 20));
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    NetworkConfig c;
    c.vocab = 1024;
    c.d_model = 128;
    c.n_layers = 4;
    c.n_heads = 4;
    c.n_kv_heads = 4;
    c.d_ff = 512;
    c.max_positions = T;
    c.n_prefix = 8;
    c.obs_dim = 16;
    c.projector_hidden = 256;

    // Random tokens and targets on every position but the prefix slots: the language-modelling
    // case, the largest cross-entropy the trainer will see.
    Batch batch;
    batch.size = B;
    batch.length = T;
    std::mt19937_64 gen(1);
    for (int64_t b = 0; b < B; ++b)
        for (int64_t t = 0; t < T; ++t) {
            const bool slot = t >= 1 && t <= c.n_prefix;
            batch.tokens.push_back(slot ? -1 : static_cast<int64_t>(gen() % c.vocab));
            batch.targets.push_back(slot ? -1 : static_cast<int64_t>(gen() % c.vocab));
        }
    std::normal_distribution<float> normal;
    for (int64_t i = 0; i < B * c.n_prefix * c.obs_dim; ++i) batch.observations.push_back(normal(gen));

    const auto products = step_products(c, B, T);
    double flops = 0;
    for (const auto& p : products) flops += 2.0 * p.M * p.N * p.K * p.count;
    Network<float> probe(c);
    std::printf(
        "policy network: %lld layers, d_model %lld, d_ff %lld, %lld heads, vocab %lld, %lld prefix vectors; "
        "%zu parameters\n",
        (long long)c.n_layers, (long long)c.d_model, (long long)c.d_ff, (long long)c.n_heads, (long long)c.vocab,
        (long long)c.n_prefix, probe.parameters().size());
    std::printf("batch %lld x %lld positions; %.2f GFLOP of matrix products per step (OpenBLAS core %s)\n",
                (long long)B, (long long)T, flops / 1e9, openblas_get_corename());
    std::printf("%7s %10s %12s %11s %10s %12s %12s %7s\n", "threads", "step ms", "tokens/s", "samples/s", "GFLOP/s",
                "sgemm ms", "sgemm GF/s", "ratio");

    for (int threads = 1; threads <= thread_count(0); threads *= 2) {
        // The floor: the step's products as bare sgemm calls, OpenBLAS threading itself.
        std::vector<float> A, Bm, C;
        for (const auto& p : products) {
            A.resize(std::max<size_t>(A.size(), p.M * p.K));
            Bm.resize(std::max<size_t>(Bm.size(), p.K * p.N));
            C.resize(std::max<size_t>(C.size(), p.M * p.N));
        }
        std::fill(A.begin(), A.end(), 0.5f);
        std::fill(Bm.begin(), Bm.end(), 0.25f);
        openblas_set_num_threads(threads);
        const double floor_s = bench::median_seconds(5, [&] {
            for (const auto& p : products)
                for (int64_t i = 0; i < p.count; ++i)
                    cblas_sgemm(CblasRowMajor, p.ta ? CblasTrans : CblasNoTrans, p.tb ? CblasTrans : CblasNoTrans,
                                static_cast<int>(p.M), static_cast<int>(p.N), static_cast<int>(p.K), 1.0f, A.data(),
                                static_cast<int>(p.ta ? p.M : p.K), Bm.data(), static_cast<int>(p.tb ? p.K : p.N), 0.0f,
                                C.data(), static_cast<int>(p.N));
        });

        Network<float> net(c);
        net.init(1000);
        AdamW opt(AdamWConfig{}, net.tensors());
        for (int i = 0; i < 2; ++i) train_step(net, opt, batch, 1e-3, threads);  // warm the buffers
        const double step_s = bench::median_seconds(7, [&] { train_step(net, opt, batch, 1e-3, threads); });
        std::printf("%7d %10.1f %12.0f %11.1f %10.1f %12.1f %12.1f %7.2f\n", threads, step_s * 1e3, B * T / step_s,
                    B / step_s, flops / step_s / 1e9, floor_s * 1e3, flops / floor_s / 1e9, floor_s / step_s);
    }
    std::printf(
        "(a step: forward, backward, gradient clipping and AdamW over every parameter; ratio: the sgemm floor\n"
        " over the step time, 1 = nothing but the products)\n");
    return 0;
}
