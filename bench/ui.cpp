// CPU time of one frame of the workbench's candidate list over a 7B-shaped list: every neuron of
// OpenVLA-7B (32 x 11008 = 352,256 rows, 20 top tokens each, a 32,000-piece vocabulary) listed,
// rendered headless (OSMesa), the selection moving each frame so that the list scrolls. Measured
// with the main thread's CPU clock: ImGui's frame (panel code, clipping, draw lists), which is what
// the list costs whatever renders it; OSMesa's software rasterisation (llvmpipe threads, process
// CPU clock) is reported beside it. The floor is an empty ImGui frame; the target 16 ms (60 Hz).
// Also timed: the once-per-change costs (re-sorting, text filter), which are not per frame.
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include <imgui.h>

#include <CLI/CLI.hpp>

#include "ui/backend.h"
#include "ui/panels.h"
#include "src/core/provenance.h"

using namespace interp;
using namespace interp::ui;

namespace {

double cpu_ms(clockid_t clock) {
    timespec t{};
    clock_gettime(clock, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

struct Stats {
    double median = 0, p95 = 0;
};

Stats stats(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 95 / 100)]};
}

// 352,256 rows of made-up pieces, cosines and purities.
void fill(State& state) {
    const int layers = 32, d_ff = 11008, k = 20, vocab = 32000;
    std::mt19937 rng(1);
    std::vector<std::string> pieces(vocab);
    const char* syllables[] = {"ar", "mo", "ve", "up", "do", "wn", "le", "ft", "ri", "ght", "ca", "to", "sp", "ee", "d"};
    for (int i = 0; i < vocab; ++i) {
        std::string p(i % 3 ? "\xe2\x96\x81" : "");
        for (int s = 0; s < 1 + i % 3; ++s) p.append(syllables[rng() % 15]);
        pieces[i] = p;
    }
    Candidates cand;
    cand.model.fingerprint = "bench";
    cand.neurons.reserve(static_cast<size_t>(layers) * d_ff);
    std::uniform_real_distribution<float> u(0, 1);
    for (int l = 0; l < layers; ++l)
        for (int i = 0; i < d_ff; ++i) {
            Neuron n;
            n.layer = l, n.index = i, n.flat = static_cast<int64_t>(l) * d_ff + i;
            n.matched_token = "up";
            n.cosine = u(rng), n.purity = u(rng);
            n.top_tokens.reserve(k);
            for (int j = 0; j < k; ++j) {
                const int32_t id = static_cast<int32_t>(rng() % vocab);
                n.top_tokens.push_back({id, pieces[id], 1.0f / (j + 2), j == 0});
            }
            cand.neurons.push_back(std::move(n));
        }
    state.set_candidates(std::move(cand), "");
}

}  // namespace

int main(int argc, char** argv) {
    int frames = 200;
    CLI::App app("bench/ui: CPU time of a workbench frame over a 7B-sized candidate list, against an empty frame and 16 ms");
    app.add_option("FRAMES", frames, "Frames drawn")->capture_default_str()->check(CLI::PositiveNumber);
    CLI11_PARSE(app, argc, argv);
    std::printf("CPU: %s\n", interp::cpu_name().c_str());
    const int width = 1280, height = 800;
    State state;
    double t0 = cpu_ms(CLOCK_PROCESS_CPUTIME_ID);
    fill(state);
    std::printf("list: %zu rows (32 x 11008), built in %.0f ms CPU\n", state.rows().size(), cpu_ms(CLOCK_PROCESS_CPUTIME_ID) - t0);

    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    fonts_load();
    style_apply();
    auto backend = backend_osmesa(width, height);
    Panels panels(state, nullptr);

    auto frame = [&](bool list, bool raster, double& ui_ms, double& raster_ms) {
        const double a = cpu_ms(CLOCK_THREAD_CPUTIME_ID);
        backend->begin_frame();
        ImGui::NewFrame();
        if (list) panels.draw_candidate_list_only();
        else {
            ImGui::Begin("empty");
            ImGui::End();
        }
        ImGui::Render();
        ui_ms = cpu_ms(CLOCK_THREAD_CPUTIME_ID) - a;
        const double b = cpu_ms(CLOCK_PROCESS_CPUTIME_ID);
        if (raster) backend->render(), backend->present();
        raster_ms = cpu_ms(CLOCK_PROCESS_CPUTIME_ID) - b;
    };
    double ui = 0, raster = 0;
    for (int i = 0; i < 10; ++i) frame(true, true, ui, raster);  // warm up: font atlas, first layout
    std::vector<double> empty, list_ui, list_raster;
    for (int i = 0; i < frames; ++i) {
        frame(false, false, ui, raster);
        empty.push_back(ui);
    }
    for (int i = 0; i < frames; ++i) {
        state.move_selection(97);  // scrolls the list a little every frame
        if (state.selected_position() + 1 == static_cast<int64_t>(state.view().size())) state.select(0);
        frame(true, true, ui, raster);
        list_ui.push_back(ui);
        list_raster.push_back(raster);
    }
    std::vector<double> sort_ms, filter_ms;
    for (int i = 0; i < 5; ++i) {
        ViewParams p;
        p.sort = i % 2 ? SortKey::cosine : SortKey::purity;
        p.descending = true;
        double a = cpu_ms(CLOCK_THREAD_CPUTIME_ID);
        state.set_view(p);
        sort_ms.push_back(cpu_ms(CLOCK_THREAD_CPUTIME_ID) - a);
        p.text = i % 2 ? "spee" : "ght";
        a = cpu_ms(CLOCK_THREAD_CPUTIME_ID);
        state.set_view(p);
        filter_ms.push_back(cpu_ms(CLOCK_THREAD_CPUTIME_ID) - a);
    }
    const double target = 16.0;
    const Stats e = stats(empty), l = stats(list_ui), r = stats(list_raster), s = stats(sort_ms), f = stats(filter_ms);
    std::printf("\n%-52s %10s %10s %12s\n", "measurement (CPU ms)", "median", "p95", "vs 16 ms");
    std::printf("%-52s %10.3f %10.3f %12.3f\n", "floor: empty ImGui frame", e.median, e.p95, e.median / target);
    std::printf("%-52s %10.3f %10.3f %12.3f\n", "candidate list frame (352,256 rows, main thread)", l.median, l.p95, l.median / target);
    std::printf("%-52s %10.3f %10.3f %12s\n", "  + OSMesa rasterisation of it, 1280x800 (process)", r.median, r.p95, "-");
    std::printf("%-52s %10.1f %10.1f %12s\n", "re-sort on a header click (once per change)", s.median, s.p95, "-");
    std::printf("%-52s %10.1f %10.1f %12s\n", "text filter over every top token (once per edit)", f.median, f.p95, "-");
    std::printf("(%d frames each; target %.0f ms per frame at 60 Hz)\n", frames, target);
    backend.reset();
    ImGui::DestroyContext();
    return 0;
}
