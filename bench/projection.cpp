// bench/projection: seconds per 7B-shaped layer of the vocabulary projection (11008 neurons x
// 32064 vocabulary rows x 4096), for the f32 path (OpenBLAS sgemm) and the BF16 kernel, beside
// the floor: the bare OpenBLAS sgemm of the same logits, timed in the same run, and for the same
// layer in llama.cpp's Q4_K_M (a GGUF written by interp convert from the BF16 model: layer 0's
// ffn_down in Q4_K, output.weight in Q6_K), whose target is within 1.3x of the BF16 row. Peak RSS
// is that of an `interp project` child process over two full-size layers. Not a test: it asserts
// nothing.
//
//   build/bench/projection [--repeats N] [--bf16-model DIR] [--f32-model DIR] [--gguf FILE]
// Models default to `interp synth --preset openvla-7b` with 2 layers (bf16) and 1 layer (f32),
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
    std::string gguf_path = "build/bench-models/openvla-7b-2-q4_k_m.gguf";
    CLI::App app("bench/projection: one 7B-shaped layer's vocabulary projection per kernel, against the same run's bare sgemm");
    app.add_option("--repeats", repeats, "Runs per row (the median is shown)")->capture_default_str();
    app.add_option("--bf16-model", bf16_dir, "BF16 checkpoint (written on first use)")->capture_default_str();
    app.add_option("--f32-model", f32_dir, "F32 checkpoint (written on first use)")->capture_default_str();
    app.add_option("--gguf", gguf_path, "Q4_K_M GGUF of the BF16 checkpoint (written on first use)")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    const std::string interp = (std::filesystem::path(argv[0]).parent_path().parent_path() / "interp").string();
    Checkpoint bf16_model(ensure_model(bf16_dir, DType::BF16, 2));
    Checkpoint f32_model(ensure_model(f32_dir, DType::F32, 1));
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

    // The floor: the bare sgemm of the same logits, [M x K] x [K x N] in f32.
    double floor_s;
    {
        std::vector<float> a(M * K), c(M * N), w(N * K);
        f32_model.layer(0, LayerWeight::down_proj).column_to_f32(0, a.data());  // values do not matter for time
        std::memcpy(w.data(), f32_model.lm_head().data, w.size() * sizeof(float));
        for (size_t i = 0; i < a.size(); ++i) a[i] = w[i % w.size()];
        floor_s = bench::median_seconds(repeats, [&] {
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.0f, a.data(), K, w.data(), K, 0.0f, c.data(), N);
        });
    }

    struct Row {
        const char* what;
        double seconds;
        double rss_mib;
    };
    std::vector<Row> rows;
    ProjectionOptions o;
    o.kernel = ProjectionKernel::f32;
    rows.push_back({"f32 path, F32 checkpoint", bench::median_seconds(repeats, [&] { project_layer(f32_model, 0, o); }),
                    child_peak_rss_mib(interp, bf16_dir, "f32")});
    rows.push_back({"f32 path, BF16 checkpoint", bench::median_seconds(repeats, [&] { project_layer(bf16_model, 0, o); }), -1});
    rows.push_back({"f32 path, Q4_K_M GGUF", bench::median_seconds(repeats, [&] { project_layer(gguf_model, 0, o); }), -1});
    if (gemm_bf16_available()) {
        o.kernel = ProjectionKernel::bf16;
        rows.push_back({"bf16 kernel, BF16 checkpoint", bench::median_seconds(repeats, [&] { project_layer(bf16_model, 0, o); }),
                        child_peak_rss_mib(interp, bf16_dir, "bf16")});
        rows.push_back({"bf16 kernel, Q4_K_M GGUF", bench::median_seconds(repeats, [&] { project_layer(gguf_model, 0, o); }),
                        child_peak_rss_mib(interp, gguf_path, "bf16")});
    }

    std::printf("%-34s %9s %9s %12s %12s\n", "measurement (median)", "s/layer", "GFLOP/s", "vs sgemm", "peak RSS");
    std::printf("%-34s %9.2f %9.0f %12.3f %12s\n", "floor: bare sgemm of the logits", floor_s, gflop / floor_s, 1.0, "-");
    for (const auto& r : rows) {
        char rss[32] = "-";
        if (r.rss_mib > 0) std::snprintf(rss, sizeof rss, "%.0f MiB", r.rss_mib);
        std::printf("%-34s %9.2f %9.0f %12.3f %12s\n", r.what, r.seconds, gflop / r.seconds, r.seconds / floor_s, rss);
    }
    std::printf("(vs sgemm: time over the floor's time, lower is faster; peak RSS: interp project over 2 layers)\n");
    if (rows.size() == 5)
        std::printf("Q4_K_M GGUF over BF16 checkpoint, bf16 kernel: %.2f (target: at most 1.3)\n", rows[4].seconds / rows[3].seconds);
    return 0;
}
