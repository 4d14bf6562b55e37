// bench/checkpoint: how fast a checkpoint opens and how fast its weights stream out of the
// memory map as f32, against the floor of this machine's memory bandwidth measured in the same
// run. Not a test: it prints a table and asserts nothing.
//
//   build/bench/checkpoint [MODEL_DIR]   (default: writes `interp synth --preset openvla-7b
//                                         --layers 2` to build/bench-models/openvla-7b-2 once)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench/median.h"
#include "src/model/checkpoint.h"
#include "src/model/synth.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::model;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
    std::string dir;
    CLI::App app("bench/checkpoint: opening a checkpoint and streaming its weights as f32, against memory bandwidth");
    app.add_option("MODEL_DIR", dir, "The checkpoint (default: a synthetic 2-layer OpenVLA-7B, written on first use)");
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    const bool synthetic = dir.empty();
    if (synthetic) dir = "build/bench-models/openvla-7b-2";
    if (synthetic && !std::filesystem::exists(dir)) {
        std::fprintf(stderr, "bench: writing %s (synthetic, openvla-7b shapes, 2 layers)\n", dir.c_str());
        SynthParams p = synth_preset("openvla-7b");
        p.layers = 2;
        std::filesystem::create_directories(std::filesystem::path(dir).parent_path());
        synth_write(dir, p, true);
    }
    Checkpoint ck(dir);
    const auto views = ck.weights();
    uint64_t bytes = 0, numel = 0;
    for (const auto* w : views) bytes += w->numel() * dtype_size(w->dtype), numel += w->numel();

    // Floors: reading the mapped bytes (sum of 64-bit words) and a memcpy of the same size.
    volatile uint64_t sink = 0;
    const double read_s = bench::median_seconds(5, [&] {
        uint64_t s = 0;
        for (const auto* w : views) {
            const uint8_t* p = w->data;
            const size_t n = w->numel() * dtype_size(w->dtype) / 8;
            for (size_t i = 0; i < n; ++i) {
                uint64_t x;
                std::memcpy(&x, p + 8 * i, 8);
                s += x;
            }
        }
        sink = s;
    });
    std::unique_ptr<uint8_t[]> a(new uint8_t[bytes]), b(new uint8_t[bytes]);
    std::memset(a.get(), 1, bytes);
    std::memset(b.get(), 2, bytes);
    const double copy_s = bench::median_seconds(5, [&] { std::memcpy(b.get(), a.get(), bytes); });

    const double open_s = bench::median_seconds(5, [&] { Checkpoint again(dir); });
    std::vector<float> row(std::max<int64_t>(ck.config().d_model, ck.config().d_ff));
    const double convert_s = bench::median_seconds(3, [&] {
        float s = 0;
        for (const auto* w : views)
            for (int64_t r = 0; r < w->rows(); r += (w->shape.size() == 2 ? 1 : w->rows())) {
                if (w->shape.size() == 2)
                    w->row_to_f32(r, row.data());
                else
                    convert_to_f32(w->dtype, w->data, row.data(), w->rows());
                s += row[0];
            }
        sink = sink + static_cast<uint64_t>(s);
    });

    const double gib = bytes / double(1ull << 30);
    std::printf("checkpoint  %s (%s, %zu tensors, %.2f GiB of LLaMA weights, %.0f M parameters)\n", dir.c_str(),
                std::string(dtype_name(ck.dtype())).c_str(), views.size(), gib, numel / 1e6);
    std::printf("%-34s %10s %12s %10s\n", "measurement", "median s", "GiB/s", "vs read");
    std::printf("%-34s %10.4f %12.2f %10.2f\n", "floor: read mapped bytes", read_s, gib / read_s, 1.0);
    std::printf("%-34s %10.4f %12.2f %10.2f\n", "floor: memcpy same size", copy_s, gib / copy_s, read_s / copy_s);
    std::printf("%-34s %10.4f %12s %10s\n", "open + validate + fingerprint", open_s, "-", "-");
    std::printf("%-34s %10.4f %12.2f %10.2f\n", "stream all weights as f32 rows", convert_s, gib / convert_s,
                read_s / convert_s);
    return 0;
}
