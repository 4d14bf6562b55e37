// bench/projection: seconds per 7B-shaped layer of the vocabulary projection (11008 neurons x
// 32064 vocabulary rows x 4096), for the f32 path (OpenBLAS sgemm) and the BF16 kernel, beside
// the floor: the bare OpenBLAS sgemm of the same logits, timed in the same rounds (each round the
// floor, then every path once; ratios are taken within a round), and for the same
// layer in llama.cpp's Q4_K_M (a GGUF written by interp convert from the BF16 model: layer 0's
// ffn_down in Q4_K, output.weight in Q6_K), whose target is within 1.3x of the BF16 row. Peak RSS
// is that of an `interp project` child process over two full-size layers. Not a test: it asserts
// nothing.
//
//   build/bench/projection [--repeats N] [--bf16-model DIR] [--f32-model DIR] [--f16-model DIR] [--gguf FILE]
// Models default to `interp synth --preset openvla-7b` with 2 layers (bf16) and 1 layer (f32, f16),
// and that bf16 model converted to Q4_K_M, written under build/bench-models/ the first time.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include <cblas.h>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "interp/projection.h"
#include "src/core/gemm-bf16.h"
#include "src/core/provenance.h"
#include "src/model/gguf-model.h"
#include "src/model/synth.h"

using namespace interp;
using namespace interp::model;
using Clock = std::chrono::steady_clock;

namespace {


std::string ensure_model(const std::string& dir, DType dtype, int64_t layers) {
    if (!std::filesystem::exists(dir)) {
        std::fprintf(stderr, "bench: writing %s (synthetic, openvla-7b shapes, %lld layers, %s)\n", dir.c_str(),
                     static_cast<long long>(layers), std::string(dtype_name(dtype)).c_str());
        SynthParams p = synth_preset("openvla-7b");
        p.layers = layers;
        p.dtype = dtype;
        p.plants = synth_parse_plants("up@0:17");
        std::filesystem::create_directories(std::filesystem::path(dir).parent_path());
        synth_write(dir, p, true);
    }
    return dir;
}

std::string ensure_gguf(const std::string& path, const Checkpoint& from) {
    if (!std::filesystem::exists(path)) {
        std::fprintf(stderr, "bench: writing %s (%s as Q4_K_M)\n", path.c_str(), from.dir().c_str());
        checkpoint_write_gguf(from, GgufFileType::q4_k_m, path, "");
    }
    return path;
}

// Peak RSS in MiB of `interp project` over layers 0-1 of `model`, run as a child process.
double child_peak_rss_mib(const std::string& interp, const std::string& model, const std::string& kernel) {
    const std::string out = "build/bench-models/rss-probe.safetensors";
    pid_t pid = fork();
    if (pid == 0) {
        execl(interp.c_str(), interp.c_str(), "project", model.c_str(), "--layers", "0-1", "--kernel", kernel.c_str(),
              "--quiet", "--out", out.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    int status = 0;
    struct rusage usage {};
    wait4(pid, &status, 0, &usage);
    std::filesystem::remove(out);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
    return usage.ru_maxrss / 1024.0;
}

}  // namespace

int main(int argc, char** argv) {
    int repeats = 3;
    std::string bf16_dir = "build/bench-models/openvla-7b-2", f32_dir = "build/bench-models/openvla-7b-f32-1";
    std::string f16_dir = "build/bench-models/openvla-7b-f16-1";
    std::string gguf_path = "build/bench-models/openvla-7b-2-q4_k_m.gguf";
    CLI::App app("bench/projection: one 7B-shaped layer's vocabulary projection per kernel, against the same run's bare sgemm");
    app.add_option("--repeats", repeats, "Rounds (the floor, then every path once); medians are shown")->capture_default_str();
    app.add_option("--bf16-model", bf16_dir, "BF16 checkpoint (written on first use)")->capture_default_str();
    app.add_option("--f32-model", f32_dir, "F32 checkpoint (written on first use)")->capture_default_str();
    app.add_option("--f16-model", f16_dir, "F16 checkpoint (written on first use)")->capture_default_str();
    app.add_option("--gguf", gguf_path, "Q4_K_M GGUF of the BF16 checkpoint (written on first use)")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    const std::string interp = (std::filesystem::path(argv[0]).parent_path().parent_path() / "interp").string();
    Checkpoint bf16_model(ensure_model(bf16_dir, DType::BF16, 2));
    Checkpoint f32_model(ensure_model(f32_dir, DType::F32, 1));
    Checkpoint f16_model(ensure_model(f16_dir, DType::F16, 1));
    Checkpoint gguf_model(ensure_gguf(gguf_path, bf16_model));
    const int64_t M = f32_model.config().d_ff, N = f32_model.lm_head().rows(), K = f32_model.config().d_model;
    const double gflop = 2.0 * M * N * K / 1e9;
    const char* core = openblas_get_corename();
    const std::string cpu = cpu_name();
    std::printf("CPU: %s, %d cores, AVX512-BF16 %s (the bf16 rows %s)\n", cpu.c_str(), static_cast<int>(std::thread::hardware_concurrency()),
                gemm_bf16_available() ? "found" : "absent", gemm_bf16_available() ? "run" : "are left out");
    std::printf("auto on the BF16 checkpoint: %s\n", projection_kernel_summary(bf16_model, ProjectionOptions{}).c_str());
    std::printf("projection of one layer: %lld neurons x %lld vocabulary rows x %lld = %.0f GFLOP; OpenBLAS core %s, %d threads\n",
                static_cast<long long>(M), static_cast<long long>(N), static_cast<long long>(K), gflop, core,
                openblas_get_num_threads());

    // Rounds: each times the floor (the bare sgemm of the same logits, [M x K] x [K x N] in f32)
    // and then every path once, and each path's ratio to the floor is taken within its round. The
    // machine is shared and its rate drifts by tens of percent over a minute, so a ratio of two
    // times taken seconds apart follows it less than one of medians taken minutes apart.
    struct Row {
        const char* what;
        const Checkpoint& model;
        ProjectionKernel kernel;
        std::string rss_of;  // the model whose `interp project` peak RSS this row shows, if any
        std::vector<double> seconds, ratios;
        double rss_mib = -1;
    };
    std::vector<Row> rows;
    rows.push_back({"f32 path, F32 checkpoint", f32_model, ProjectionKernel::f32, bf16_dir, {}, {}});
    rows.push_back({"f32 path, BF16 checkpoint", bf16_model, ProjectionKernel::f32, "", {}, {}});
    rows.push_back({"f32 path, F16 checkpoint", f16_model, ProjectionKernel::f32, "", {}, {}});
    rows.push_back({"f32 path, Q4_K_M GGUF", gguf_model, ProjectionKernel::f32, "", {}, {}});
    const bool bf16_rows = gemm_bf16_available();
    if (bf16_rows) {
        rows.push_back({"bf16 kernel, BF16 checkpoint", bf16_model, ProjectionKernel::bf16, bf16_dir, {}, {}});
        rows.push_back({"bf16 kernel, Q4_K_M GGUF", gguf_model, ProjectionKernel::bf16, gguf_path, {}, {}});
    }
    std::vector<double> floor_seconds;
    {
        std::vector<float> a(M * K), c(M * N), w(N * K);
        std::memcpy(w.data(), f32_model.lm_head().data, w.size() * sizeof(float));
        for (size_t i = 0; i < a.size(); ++i) a[i] = w[i % w.size()];  // values do not matter for time
        const int blas_threads = openblas_get_num_threads();
        for (int round = 0; round < repeats; ++round) {
            openblas_set_num_threads(blas_threads);  // project_layer leaves OpenBLAS on one thread
            floor_seconds.push_back(bench::median_seconds(1, [&] {
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.0f, a.data(), K, w.data(), K, 0.0f, c.data(), N);
            }));
            for (Row& r : rows) {
                ProjectionOptions o;
                o.kernel = r.kernel;
                r.seconds.push_back(bench::median_seconds(1, [&] { project_layer(r.model, 0, o); }));
                r.ratios.push_back(r.seconds.back() / floor_seconds.back());
            }
            std::fprintf(stderr, "bench: round %d of %d done\n", round + 1, repeats);
        }
    }
    for (Row& r : rows)
        if (!r.rss_of.empty()) r.rss_mib = child_peak_rss_mib(interp, r.rss_of, projection_kernel_name(r.kernel));

    const double floor_s = bench::median(floor_seconds);
    std::printf("%d rounds; seconds are medians over them, \"vs sgemm\" the median of each round's own ratio\n", repeats);
    std::printf("%-34s %9s %9s %12s %15s %12s\n", "measurement", "s/layer", "GFLOP/s", "vs sgemm", "range", "peak RSS");
    std::printf("%-34s %9.2f %9.0f %12.3f %15s %12s\n", "floor: bare sgemm of the logits", floor_s, gflop / floor_s, 1.0, "-", "-");
    for (const Row& r : rows) {
        char rss[32] = "-";
        if (r.rss_mib > 0) std::snprintf(rss, sizeof rss, "%.0f MiB", r.rss_mib);
        const auto [lo, hi] = std::minmax_element(r.ratios.begin(), r.ratios.end());
        const double s = bench::median(r.seconds);
        std::printf("%-34s %9.2f %9.0f %12.3f %7.3f - %5.3f %12s\n", r.what, s, gflop / s, bench::median(r.ratios), *lo, *hi, rss);
    }
    std::printf("(vs sgemm: a path's time over its round's floor time, lower is faster; its rate as a share of the\n"
                " sgemm rate is 1 / that; peak RSS: interp project over 2 layers)\n");
    if (bf16_rows)  // the last two rows
        std::printf("Q4_K_M GGUF over BF16 checkpoint, bf16 kernel: %.2f (target: at most 1.3)\n",
                    bench::median(rows.back().seconds) / bench::median(rows[rows.size() - 2].seconds));
    return 0;
}
