// bench/engine: prefill and decode speed of the forward pass (src/model/engine.h) against their
// floors, measured in the same run: decoding reads every weight once per token, so its floor is
// the weight bytes over the memory bandwidth of reading them (two threads); prefill is matrix
// products, so its floor is their FLOPs at the sgemm rate of this machine. Not a test.
//
//   build/bench/engine [MODEL_DIR ...]   (default: build/bench-models/openvla-7b-2, a 7B-shaped
//                                          model of 2 layers, and a small synthetic one)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <cblas.h>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "bench/read-floor.h"
#include "src/core/threads.h"
#include "src/model/engine.h"
#include "src/model/synth.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::model;

int main(int argc, char** argv) {
    std::vector<std::string> dirs;
    CLI::App app("bench/engine: the forward pass's prefill and decode against the sgemm rate and memory bandwidth");
    app.add_option("MODEL_DIR", dirs, "Checkpoints (default: synthetic 8x1024, 8x2048 and 2-layer OpenVLA-7B, written on first use)");
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    if (dirs.empty()) {
        dirs = {"build/bench-models/small-8x1024", "build/bench-models/medium-8x2048", "build/bench-models/openvla-7b-2"};
        const int64_t widths[] = {1024, 2048};
        for (int i = 0; i < 2; ++i) {
            if (std::filesystem::exists(dirs[i])) continue;
            SynthParams p;
            p.layers = 8;
            p.d_model = widths[i];
            p.d_ff = widths[i] * 11 / 4;
            p.n_heads = widths[i] / 64;
            p.vocab = 8000;
            p.dtype = DType::BF16;
            p.quiet = true;
            std::filesystem::create_directories("build/bench-models");
            synth_write(dirs[i], p, true);
        }
        if (!std::filesystem::exists(dirs[2])) {
            SynthParams p = synth_preset("openvla-7b");
            p.layers = 2;
            p.quiet = true;
            synth_write(dirs[2], p, true);
        }
    }
    const int threads = thread_count(0);

    // The sgemm rate at a prefill-like shape: 128 tokens x 4096 x 11008.
    const int64_t M = 128, N = 11008, K = 4096;
    std::vector<float> a(M * K, 0.5f), b(N * K, 0.25f), c(M * N);
    openblas_set_num_threads(threads);
    const double gemm_s = bench::median_seconds(7, [&] {
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.0f, a.data(), K, b.data(), K, 0.0f, c.data(), N);
    });
    const double gemm_rate = 2.0 * M * N * K / gemm_s;
    std::printf("sgemm at 128 x 11008 x 4096: %.0f GFLOP/s (OpenBLAS core %s, %d threads)\n", gemm_rate / 1e9,
                openblas_get_corename(), threads);
    std::printf("%-38s %6s %10s %12s %10s %12s %12s %10s\n", "model", "dtype", "GB/token", "read GB/s", "decode t/s",
                "floor t/s", "prefill t/s", "floor t/s");

    for (const auto& dir : dirs) {
        Checkpoint ck(dir);
        // A decoded token reads every weight but the embedding matrix (one row of it), unless that
        // matrix is also the lm_head.
        std::vector<const WeightView*> views;
        for (const WeightView* w : ck.weights())
            if (w != &ck.embed_tokens() || ck.lm_head_tied()) views.push_back(w);
        uint64_t bytes = 0, params = 0;
        for (const auto* w : views) bytes += w->numel() * dtype_size(w->dtype), params += w->numel();
        // Floor for decoding: two threads reading every weight byte once.
        const double read_s = bench::read_seconds(views, threads, 7);
        Engine engine(ck, threads);
        std::vector<int64_t> prompt(128);
        for (size_t i = 0; i < prompt.size(); ++i) prompt[i] = 1 + static_cast<int64_t>(i * 7919 % 300);
        const double prefill_s = bench::median_seconds(3, [&] {
            EngineState st = engine.new_state();
            engine.forward(st, prompt, false);
        });
        EngineState st = engine.new_state();
        engine.forward(st, {1, 2, 3, 4}, false);
        const int steps = 8;
        const double decode_s = bench::median_seconds(3, [&] {
            for (int i = 0; i < steps; ++i) engine.forward(st, {5}, false);
        }) / steps;
        const double prefill_floor = 2.0 * params * prompt.size() / gemm_rate;
        std::printf("%-38s %6s %10.3f %12.1f %10.2f %12.2f %12.1f %10.1f\n",
                    std::filesystem::path(dir).filename().c_str(), std::string(dtype_name(ck.dtype())).c_str(), bytes / 1e9,
                    bytes / read_s / 1e9, 1.0 / decode_s, 1.0 / read_s, prompt.size() / prefill_s,
                    prompt.size() / prefill_floor);
    }
    std::printf("(decode floor: weight bytes at the read bandwidth; prefill floor: 2 x parameters x 128 tokens at the\n"
                " sgemm rate; attention is left out of both floors)\n");
    return 0;
}
