// bench/openvla_step: one OpenVLA action (src/vla/openvla.h) stage by stage at the 7B shapes, each
// against its floor measured in the same run. The towers, the projector and the prefill are matrix
// products: their floor is their FLOPs at this machine's rate for the arithmetic they run, sgemm's
// for f32 activations (the default) and the BF16 kernel's for --activations bf16, both printed.
// Decoding reads every weight once per token: its floor is those bytes at the read bandwidth.
// Not a test.
//
// The default model is build/bench-models/openvla-7b-vision: the real towers and projector with 2
// of the 32 LLaMA layers (bf16), written on first use. The language model's rows are per layer
// and extrapolated to 32 layers, which is what a full checkpoint runs.
//
//   build/bench/openvla_step [MODEL_DIR] [--repeats N] [--activations f32|bf16]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <cblas.h>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "bench/read-floor.h"
#include "src/core/error.h"
#include "src/core/gemm-bf16.h"
#include "src/core/threads.h"
#include "src/model/synth.h"
#include "src/vision/image.h"
#include "src/vla/openvla.h"

using namespace interp;

namespace {

std::string cpu_name() {
    FILE* f = std::fopen("/proc/cpuinfo", "r");
    char line[512];
    std::string name = "unknown CPU";
    while (f && std::fgets(line, sizeof line, f))
        if (std::strncmp(line, "model name", 10) == 0) {
            name = std::strchr(line, ':') + 2;
            name.pop_back();
            break;
        }
    if (f) std::fclose(f);
    return name;
}

// VmHWM from /proc/self/status: the most memory this process has held resident.
double resident_peak_bytes() {
    FILE* f = std::fopen("/proc/self/status", "r");
    char line[256];
    double kib = 0;
    while (f && std::fgets(line, sizeof line, f))
        if (std::strncmp(line, "VmHWM:", 6) == 0) kib = std::atof(line + 6);
    if (f) std::fclose(f);
    return kib * 1024.0;
}

void row(const char* stage, double seconds, double floor_seconds, const std::string& note) {
    std::printf("%-34s %10.3f %10.3f %7.2f   %s\n", stage, seconds, floor_seconds, seconds / floor_seconds, note.c_str());
}

}  // namespace

int main(int argc, char** argv) {
    std::string dir = "build/bench-models/openvla-7b-vision";
    int repeats = 3;
    std::string activations_name = "f32";
    CLI::App app("bench/openvla_step: one OpenVLA action, stage by stage, against the sgemm rate and the read bandwidth");
    app.add_option("MODEL_DIR", dir, "An OpenVLA checkpoint (default: the 7B towers with 2 LLaMA layers, written on first use)");
    app.add_option("--repeats", repeats, "Runs per stage; the median is printed")->check(CLI::PositiveNumber);
    app.add_option("--activations", activations_name, "f32, or bf16 (activations rounded to bf16 on the BF16 kernel)")
        ->check(CLI::IsMember({"f32", "bf16"}))
        ->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    if (!std::filesystem::exists(dir)) {
        model::SynthParams p = model::synth_preset("openvla-7b");
        p.layers = 2;
        p.shards = 1;
        std::filesystem::create_directories(std::filesystem::path(dir).parent_path());
        model::synth_write(dir, p, true);
    }
    const int threads = thread_count(0);
    const model::Activations activations = *model::activations_from_name(activations_name);
    vla::OpenVlaOptions options;
    options.activations = activations;
    const vla::OpenVlaModel vla(dir, threads, options);
    const model::Checkpoint& ck = vla.checkpoint();
    const vision::OpenVlaVision& v = vla.vision();

    // Floors, measured now: the best sgemm rate over the stages' shapes (a tower's MLP, the projector's
    // fc1, a prefill's FFN), the BF16 kernel's at the same shapes, and the read bandwidth.
    struct Shape {
        int64_t M, N, K;
    };
    const Shape shapes[] = {{261, 4096, 1024}, {256, 8704, 2176}, {278, 11008, 4096}};
    double sgemm_rate = 0, bf16_rate = 0;
    std::string sgemm_at;
    // Measured before and after the stages, the best kept: this shared machine's rate drifts.
    auto measure_gemm_floors = [&] {
        openblas_set_num_threads(threads);
        for (const auto [M, N, K] : shapes) {
            std::vector<float> a(M * K, 0.5f), b(N * K, 0.25f), c(M * N);
            const double rate = 2.0 * M * N * K / bench::median_seconds(5, [&] {
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.0f, a.data(), K, b.data(), K, 0.0f, c.data(), N);
            });
            if (rate > sgemm_rate) sgemm_rate = rate, sgemm_at = cat(M, " x ", N, " x ", K);
            if (gemm_bf16_available()) {
                std::vector<uint16_t> ab(M * K, 0x3f00), bb(N * K, 0x3e80);
                bf16_rate = std::max(bf16_rate, 2.0 * M * N * K / bench::median_seconds(5, [&] {
                    gemm_bf16_abt(M, N, K, ab.data(), K, bb.data(), K, c.data(), N, threads);
                }));
            }
        }
    };
    measure_gemm_floors();
    std::vector<const model::WeightView*> llama;
    uint64_t layer_bytes = 0, layer_params = 0;
    for (const model::WeightView* w : ck.weights())
        if (w != &ck.embed_tokens() && w != &ck.lm_head() && w != &ck.final_norm())
            llama.push_back(w), layer_bytes += w->numel() * dtype_size(w->dtype), layer_params += w->numel();
    layer_bytes /= static_cast<uint64_t>(ck.config().n_layers);
    layer_params /= static_cast<uint64_t>(ck.config().n_layers);
    const double read_s = bench::read_seconds(llama, threads, 5);
    const double bandwidth = static_cast<double>(layer_bytes * ck.config().n_layers) / read_s;
    // The stages of one action, on a 256 x 256 frame.
    RgbImage frame{256, 256, std::vector<uint8_t>(256 * 256 * 3)};
    for (size_t i = 0; i < frame.rgb.size(); ++i) frame.rgb[i] = static_cast<uint8_t>(i * 2654435761u >> 24);
    std::vector<float> pixels, features, patches;
    const double resize_s = bench::median_seconds(repeats, [&] { pixels = vision::openvla_preprocess(frame, v.image()); });
    const int64_t plane = v.image() * v.image();
    const double dino_s = bench::median_seconds(repeats, [&] { v.featurizer().forward(pixels.data(), threads, activations); });
    const double siglip_s = bench::median_seconds(repeats, [&] { v.fused_featurizer().forward(pixels.data() + 3 * plane, threads, activations); });
    features = v.features(pixels.data(), threads, activations);
    const double proj_s = bench::median_seconds(repeats, [&] { patches = v.project(features, threads, activations); });

    const std::vector<int64_t> prompt = vla.prompt_tokens("put the bowl on the plate");
    const int64_t positions = 1 + v.patches() + static_cast<int64_t>(prompt.size());
    std::vector<float> inputs = vla.engine().embed({ck.tokenizer().bos_id()});
    inputs.insert(inputs.end(), patches.begin(), patches.end());
    const std::vector<float> text = vla.engine().embed(prompt);
    inputs.insert(inputs.end(), text.begin(), text.end());
    model::EngineState state = vla.engine().new_state();
    const double prefill_s = bench::median_seconds(repeats, [&] {
        state.position = 0;
        vla.engine().forward_embeddings(state, inputs, false);
    });
    const double decode_s = bench::median_seconds(repeats, [&] {
        state.position = positions;
        for (int k = 0; k < 6; ++k) vla.engine().forward(state, {ck.tokenizer().bos_id()}, false);
    });

    measure_gemm_floors();
    std::printf("%s, %d threads; OpenBLAS core %s\n", cpu_name().c_str(), threads, openblas_get_corename());
    std::printf("floors (best of before and after the stages): sgemm %.0f GFLOP/s at %s; BF16 GEMM %s; weight reads %.1f GB/s\n", sgemm_rate / 1e9,
                sgemm_at.c_str(), bf16_rate > 0 ? cat(static_cast<int>(bf16_rate / 1e9), " GFLOP/s").c_str() : "not on this CPU", bandwidth / 1e9);

    // The products' floor: the rate of the arithmetic they run.
    const double rate = activations == model::Activations::bf16 ? bf16_rate : sgemm_rate;
    std::printf("activations %s: the products' floor is the %s rate\n", activations_name.c_str(),
                activations == model::Activations::bf16 ? "BF16 GEMM" : "sgemm");
    const double L = static_cast<double>(ck.config().n_layers), full = 32.0;
    const double dino_f = v.featurizer().shape().flops(), siglip_f = v.fused_featurizer().shape().flops(), proj_f = v.projector_flops();
    const double prefill_f = 2.0 * static_cast<double>(positions) * static_cast<double>(layer_params);  // per layer
    const double lm_head_bytes = static_cast<double>(ck.lm_head().numel() * dtype_size(ck.lm_head().dtype));
    std::printf("\n%-34s %10s %10s %7s\n", "stage", "seconds", "floor", "ratio");
    row("resize + normalise", resize_s, resize_s, "(no floor: bytes, not FLOPs)");
    row("DINOv2 tower", dino_s, dino_f / rate, cat(dino_f / 1e9, " GFLOP to block ", v.featurizer().shape().read_block));
    row("SigLIP tower", siglip_s, siglip_f / rate, cat(siglip_f / 1e9, " GFLOP to block ", v.fused_featurizer().shape().read_block));
    row("projector", proj_s, proj_f / rate, cat(proj_f / 1e9, " GFLOP"));
    row("prefill, per LLaMA layer", prefill_s / L, prefill_f / rate, cat(positions, " positions, ", prefill_f / 1e9, " GFLOP"));
    // Each decode step reads every layer and the lm_head once.
    const double step_floor = (static_cast<double>(layer_bytes) * L + lm_head_bytes) / bandwidth;
    row("6 decode steps (2 layers + head)", decode_s, 6 * step_floor, cat(6 * (layer_bytes * L + lm_head_bytes) / 1e9, " GB read"));
    // At 32 layers: the prefill per layer times 32, and decoding at the ratio to its floor measured here.
    const double vision_s = resize_s + dino_s + siglip_s + proj_s;
    const double decode_32 = decode_s / (6 * step_floor) * 6 * (static_cast<double>(layer_bytes) * full + lm_head_bytes) / bandwidth;
    std::printf("\none action at 32 layers: vision %.2f s + prefill %.2f s + decoding %.2f s = %.1f s\n", vision_s,
                prefill_s / L * full, decode_32, vision_s + prefill_s / L * full + decode_32);
    uint64_t mapped = 0;
    for (const model::ShardInfo& shard : ck.shards()) mapped += shard.bytes;
    const double peak = resident_peak_bytes();
    std::printf("resident peak %.2f GiB against %.2f GiB of mapped checkpoint: %.2f (the floors' test matrices, ~0.3 GiB, included)\n",
                peak / (1 << 30), mapped / double(1 << 30), peak / static_cast<double>(mapped));
    std::printf("(floors: FLOPs at the rate above; decoding: bytes at the read bandwidth; attention left out of the\n"
                " prefill floor, and the towers' attention counted in theirs)\n");
    return 0;
}
