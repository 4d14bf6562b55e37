// bench/openvla_step: one OpenVLA action (src/vla/openvla.h) stage by stage at the 7B shapes, each
// against its floor measured in the same run. The towers, the projector and the prefill are matrix
// products: their floor is their FLOPs at this machine's rate for the arithmetic they run, sgemm's
// for f32 activations (the default) and the BF16 kernel's for --activations bf16, both printed.
// Decoding reads every weight once per token: its floor is those bytes at the read bandwidth.
// The run is --repeats rounds, each measuring the floors and then every stage once; a stage's
// ratio is taken within its round, and the medians over rounds are printed. Not a test.
//
// The default model is build/bench-models/openvla-7b-vision: the real towers and projector with 2
// of the 32 LLaMA layers (bf16), written on first use. The prefill and decoding rows time the
// checkpoint's own layers; the line for one action extrapolates them to 32, as a full checkpoint
// runs.
//
//   build/bench/openvla_step [MODEL_DIR] [--repeats N] [--activations f32|bf16]
//   build/bench/openvla_step --profile dinov2 --repeats 10     (one stage alone, for `perf record`)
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
#include "src/core/provenance.h"
#include "src/core/threads.h"
#include "src/model/synth.h"
#include "src/vision/image.h"
#include "src/vla/openvla.h"

using namespace interp;

namespace {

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


}  // namespace

int main(int argc, char** argv) {
    std::string dir = "build/bench-models/openvla-7b-vision";
    int repeats = 3;
    std::string activations_name = "f32";
    CLI::App app("bench/openvla_step: one OpenVLA action, stage by stage, against the sgemm rate and the read bandwidth");
    app.add_option("MODEL_DIR", dir, "An OpenVLA checkpoint (default: the 7B towers with 2 LLaMA layers, written on first use)");
    app.add_option("--repeats", repeats, "Rounds (floors, then every stage once); medians are printed")->check(CLI::PositiveNumber);
    app.add_option("--activations", activations_name, "f32, or bf16 (activations rounded to bf16 on the BF16 kernel)")
        ->check(CLI::IsMember({"f32", "bf16"}))
        ->capture_default_str();
    std::string profile;
    app.add_option("--profile", profile, "Run only this stage, --repeats times, and print its median: no floors, for a profiler")
        ->check(CLI::IsMember({"dinov2", "siglip", "projector", "prefill", "decode"}));
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", cpu_name().c_str());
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

    // The floors: the best sgemm rate over the stages' shapes (a tower's MLP, the projector's fc1,
    // a prefill's FFN), the BF16 kernel's at the same shapes, and the read bandwidth.
    struct Shape {
        int64_t M, N, K;
    };
    const Shape shapes[] = {{261, 4096, 1024}, {256, 8704, 2176}, {278, 11008, 4096}};
    std::string sgemm_at;
    auto sgemm_floor = [&] {
        openblas_set_num_threads(threads);
        double best = 0;
        for (const auto [M, N, K] : shapes) {
            std::vector<float> a(M * K, 0.5f), b(N * K, 0.25f), c(M * N);
            const double rate = 2.0 * M * N * K / bench::median_seconds(3, [&] {
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.0f, a.data(), K, b.data(), K, 0.0f, c.data(), N);
            });
            if (rate > best) best = rate, sgemm_at = cat(M, " x ", N, " x ", K);
        }
        return best;
    };
    auto bf16_floor = [&] {
        double best = 0;
        for (const auto [M, N, K] : shapes) {
            std::vector<uint16_t> a(M * K, 0x3f00), b(N * K, 0x3e80);
            std::vector<float> c(M * N);
            best = std::max(best, 2.0 * M * N * K / bench::median_seconds(3, [&] {
                gemm_bf16_abt(M, N, K, a.data(), K, b.data(), K, c.data(), N, threads);
            }));
        }
        return best;
    };
    std::vector<const model::WeightView*> llama;
    uint64_t layer_bytes = 0, layer_params = 0;
    for (const model::WeightView* w : ck.weights())
        if (w != &ck.embed_tokens() && w != &ck.lm_head() && w != &ck.final_norm())
            llama.push_back(w), layer_bytes += w->numel() * dtype_size(w->dtype), layer_params += w->numel();
    layer_bytes /= static_cast<uint64_t>(ck.config().n_layers);
    layer_params /= static_cast<uint64_t>(ck.config().n_layers);

    // The stages of one action, on a 256 x 256 frame.
    RgbImage frame{256, 256, std::vector<uint8_t>(256 * 256 * 3)};
    for (size_t i = 0; i < frame.rgb.size(); ++i) frame.rgb[i] = static_cast<uint8_t>(i * 2654435761u >> 24);
    std::vector<float> pixels, features, patches;
    const int64_t plane = v.image() * v.image();
    const std::vector<int64_t> prompt = vla.prompt_tokens("put the bowl on the plate");
    const int64_t positions = 1 + v.patches() + static_cast<int64_t>(prompt.size());
    model::EngineState state = vla.engine().new_state();
    std::vector<float> inputs;
    enum Stage { kResize, kDino, kSiglip, kProjector, kPrefill, kDecode, kStages };
    const char* const names[kStages] = {"resize", "dinov2", "siglip", "projector", "prefill", "decode"};
    auto run_stage = [&](int k) {
        switch (k) {
            case kResize: pixels = vision::openvla_preprocess(frame, v.image()); break;
            case kDino: v.featurizer().forward(pixels.data(), threads, activations); break;
            case kSiglip: v.fused_featurizer().forward(pixels.data() + 3 * plane, threads, activations); break;
            case kProjector: patches = v.project(features, threads, activations); break;
            case kPrefill: {
                if (inputs.empty()) {  // BOS, the projected patches, the prompt
                    inputs = vla.engine().embed({ck.tokenizer().bos_id()});
                    inputs.insert(inputs.end(), patches.begin(), patches.end());
                    const std::vector<float> text = vla.engine().embed(prompt);
                    inputs.insert(inputs.end(), text.begin(), text.end());
                }
                state.position = 0;
                vla.engine().forward_embeddings(state, inputs, false);
                break;
            }
            case kDecode:
                state.position = positions;
                for (int t = 0; t < 6; ++t) vla.engine().forward(state, {ck.tokenizer().bos_id()}, false);
                break;
        }
    };
    auto time_stage = [&](int k) {
        const auto start = std::chrono::steady_clock::now();
        run_stage(k);
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    // Once, untimed: pages faulted in and buffers grown, and the projector's input (both towers'
    // features). Under --profile only the stage and what it needs, so that a profile of the
    // process is that stage's.
    const int profiled = profile.empty() ? -1
                                         : static_cast<int>(std::find_if(names, names + kStages, [&](const char* n) { return profile == n; }) - names);
    for (int k = 0; k < kStages; ++k) {
        const bool needed = profiled < 0 || k == profiled || k == kResize || (k == kProjector && profiled > kProjector) ||
                            (k == kPrefill && profiled == kDecode);
        if (needed) run_stage(k);
        if (k == kResize && (profiled < 0 || profiled >= kProjector)) features = v.features(pixels.data(), threads, activations);
    }

    if (profiled >= 0) {  // one stage alone, for a profiler: no floors
        const double seconds = bench::median_seconds(repeats, [&] { run_stage(profiled); });
        std::printf("%d threads, activations %s: %s %.3f s (median of %d)\n", threads, activations_name.c_str(), profile.c_str(),
                    seconds, repeats);
        return 0;
    }

    // Rounds: each measures the floors and then every stage once, and each stage's ratio to its
    // floor is taken within its round. The machine is shared and its rates drift by tens of percent
    // over a minute; a ratio of two figures measured seconds apart follows the drift less than
    // one of medians taken minutes apart. The medians over rounds are printed, and the spread.
    const double L = static_cast<double>(ck.config().n_layers), full = 32.0;
    const double lm_head_bytes = static_cast<double>(ck.lm_head().numel() * dtype_size(ck.lm_head().dtype));
    const double dino_f = v.featurizer().shape().flops(), siglip_f = v.fused_featurizer().shape().flops(), proj_f = v.projector_flops();
    const double prefill_f = 2.0 * static_cast<double>(positions) * static_cast<double>(layer_params);  // per layer
    const double step_bytes = static_cast<double>(layer_bytes) * L + lm_head_bytes;  // each decode step reads them once
    std::vector<double> sgemm_rates, bf16_rates, bandwidths, seconds[kStages], ratios[kStages];
    for (int r = 0; r < repeats; ++r) {
        sgemm_rates.push_back(sgemm_floor());
        bf16_rates.push_back(gemm_bf16_available() ? bf16_floor() : 0.0);
        bandwidths.push_back(static_cast<double>(layer_bytes) * L / bench::read_seconds(llama, threads, 3));
        const double rate = activations == model::Activations::bf16 ? bf16_rates.back() : sgemm_rates.back();
        const double floors[kStages] = {0, dino_f / rate, siglip_f / rate, proj_f / rate, prefill_f * L / rate, 6 * step_bytes / bandwidths.back()};
        for (int k = 0; k < kStages; ++k) {
            seconds[k].push_back(time_stage(k));
            ratios[k].push_back(floors[k] > 0 ? seconds[k].back() / floors[k] : 1.0);
        }
    }
    const double sgemm_rate = bench::median(sgemm_rates), bf16_rate = bench::median(bf16_rates), bandwidth = bench::median(bandwidths);
    std::printf("%d threads; OpenBLAS core %s; %d rounds\n", threads, openblas_get_corename(), repeats);
    std::printf("floors (medians over the rounds): sgemm %.0f GFLOP/s (the best shape in the last round: %s); BF16 GEMM %s; weight reads %.1f GB/s\n",
                sgemm_rate / 1e9, sgemm_at.c_str(), bf16_rate > 0 ? cat(static_cast<int>(bf16_rate / 1e9), " GFLOP/s").c_str() : "not on this CPU",
                bandwidth / 1e9);
    const double rate = activations == model::Activations::bf16 ? bf16_rate : sgemm_rate;
    std::printf("activations %s: the products' floor is the %s rate\n", activations_name.c_str(),
                activations == model::Activations::bf16 ? "BF16 GEMM" : "sgemm");

    std::printf("\n%-34s %10s %10s %7s %15s\n", "stage", "seconds", "floor", "ratio", "ratio range");
    auto row = [&](const char* label, int k, double floor_s, const std::string& note) {
        const auto [lo, hi] = std::minmax_element(ratios[k].begin(), ratios[k].end());
        std::printf("%-34s %10.3f %10.3f %7.2f %7.2f - %5.2f   %s\n", label, bench::median(seconds[k]), floor_s, bench::median(ratios[k]), *lo,
                    *hi, note.c_str());
    };
    std::printf("%-34s %10.3f %10s %7s %15s   (no floor: bytes, not FLOPs)\n", "resize + normalise", bench::median(seconds[kResize]), "-", "-", "-");
    row("DINOv2 tower", kDino, dino_f / rate, cat(dino_f / 1e9, " GFLOP to block ", v.featurizer().shape().read_block));
    row("SigLIP tower", kSiglip, siglip_f / rate, cat(siglip_f / 1e9, " GFLOP to block ", v.fused_featurizer().shape().read_block));
    row("projector", kProjector, proj_f / rate, cat(proj_f / 1e9, " GFLOP"));
    row(cat("prefill, ", ck.config().n_layers, " LLaMA layers").c_str(), kPrefill, prefill_f * L / rate,
        cat(positions, " positions, ", prefill_f / 1e9, " GFLOP per layer"));
    row(cat("6 decode steps, ", ck.config().n_layers, " layers + head").c_str(), kDecode, 6 * step_bytes / bandwidth,
        cat(6 * step_bytes / 1e9, " GB read"));
    // At 32 layers: the prefill per layer times 32, and decoding's bytes at 32 layers at the
    // ratio to its floor measured here.
    const double vision_s = bench::median(seconds[kResize]) + bench::median(seconds[kDino]) + bench::median(seconds[kSiglip]) +
                            bench::median(seconds[kProjector]);
    const double prefill_32 = bench::median(seconds[kPrefill]) / L * full;
    const double decode_32 = bench::median(ratios[kDecode]) * 6 * (static_cast<double>(layer_bytes) * full + lm_head_bytes) / bandwidth;
    std::printf("\none action at 32 layers: vision %.2f s + prefill %.2f s + decoding %.2f s = %.1f s\n", vision_s, prefill_32, decode_32,
                vision_s + prefill_32 + decode_32);
    uint64_t mapped = 0;
    for (const model::ShardInfo& shard : ck.shards()) mapped += shard.bytes;
    const double peak = resident_peak_bytes();
    std::printf("resident peak %.2f GiB against %.2f GiB of mapped checkpoint: %.2f (the floors' test matrices, ~0.3 GiB, included)\n",
                peak / (1 << 30), mapped / double(1 << 30), peak / static_cast<double>(mapped));
    std::printf("(floors: FLOPs at the rate above; decoding: bytes at the read bandwidth; attention left out of the\n"
                " prefill floor, and the towers' attention counted in theirs. seconds and floor are medians over the\n"
                " rounds; ratio is the median of each round's own ratio, its stage over that round's floor, so it\n"
                " need not equal seconds / floor)\n");
    return 0;
}
