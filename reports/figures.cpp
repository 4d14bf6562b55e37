#include "reports/figures.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>

#include <plplot.h>

#include "core/error.h"

namespace interp {

namespace {

// PLplot keeps global state: one figure at a time.
std::mutex plplot_mutex;

// Starts a PNG page of width x height pixels with a white background and dark ink.
void begin(const std::string& path, int width, int height) {
    plsdev("pngcairo");
    plsfnam(path.c_str());
    plsetopt("geometry", (std::to_string(width) + "x" + std::to_string(height)).c_str());
    plscolbg(255, 255, 255);
    plinit();
    plscol0(1, 30, 30, 30);     // axes and text
    plscol0(2, 52, 101, 164);   // bars
    plscol0(3, 200, 200, 200);  // grid
    plfont(1);
    plschr(0, 0.9);
    pladv(0);
}

void end(const std::string& path) {
    plend();
    if (!std::filesystem::exists(path) || std::filesystem::file_size(path) == 0)
        fail(path, ": PLplot wrote no figure (is the cairo driver, plplot-driver-cairo, installed?)");
}

}  // namespace

Figure figure_layer_histogram(const std::string& dir, const std::string& file, const std::vector<int>& counts,
                              const std::string& title) {
    std::lock_guard<std::mutex> lock(plplot_mutex);
    const Figure fig{file, 760, 340};
    const std::string path = (std::filesystem::path(dir) / file).string();
    begin(path, fig.width, fig.height);
    const int n = std::max<int>(1, static_cast<int>(counts.size()));
    const int most = std::max(1, *std::max_element(counts.begin(), counts.end()));
    plvpor(0.09, 0.97, 0.16, 0.88);
    plwind(-0.5, n - 0.5, 0, most * 1.15);
    plcol0(3);
    plbox("", 0, 0, "g", 0, 0);
    plcol0(2);
    for (int l = 0; l < static_cast<int>(counts.size()); ++l) {
        if (counts[l] == 0) continue;
        PLFLT x[4] = {l - 0.4, l - 0.4, l + 0.4, l + 0.4}, y[4] = {0, double(counts[l]), double(counts[l]), 0};
        plfill(4, x, y);
    }
    plcol0(1);
    plbox("bcnt", n > 24 ? 4 : 1, 0, "bcntv", 0, 0);
    pllab("layer", "candidates", title.c_str());
    end(path);
    return fig;
}

Figure figure_heatmap(const std::string& dir, const std::string& file, const std::vector<std::vector<double>>& values,
                      const std::vector<std::string>& row_labels, const std::vector<std::string>& col_labels,
                      const std::string& title, double lo, double hi) {
    std::lock_guard<std::mutex> lock(plplot_mutex);
    const int rows = static_cast<int>(values.size()), cols = rows ? static_cast<int>(values[0].size()) : 0;
    const Figure fig{file, std::clamp(160 + 22 * cols, 480, 1400), std::clamp(190 + 28 * rows, 300, 900)};
    const std::string path = (std::filesystem::path(dir) / file).string();
    begin(path, fig.width, fig.height);
    // A white-to-blue colour map.
    PLFLT pos[2] = {0, 1}, r[2] = {1, 0.13}, g[2] = {1, 0.35}, b[2] = {1, 0.65};
    plscmap1l(1, 2, pos, r, g, b, nullptr);
    plvpor(0.14, 0.86, 0.26, 0.88);
    plwind(0, std::max(1, cols), 0, std::max(1, rows));
    // One filled cell per value (first row on top), coloured on the map from lo to hi.
    for (int rr = 0; rr < rows; ++rr)
        for (int c = 0; c < cols; ++c) {
            plcol1((std::clamp(values[rr][c], lo, hi) - lo) / (hi - lo));
            const double y0 = rows - 1 - rr;
            PLFLT x[4] = {double(c), double(c), c + 1.0, c + 1.0}, y[4] = {y0, y0 + 1, y0 + 1, y0};
            plfill(4, x, y);
        }
    plcol0(1);
    plbox("bc", 0, 0, "bc", 0, 0);
    plschr(0, 0.7);
    for (int c = 0; c < cols; ++c) plmtex("bv", 0.6, (c + 0.5) / cols, 1.0, col_labels[c].c_str());
    for (int rr = 0; rr < rows; ++rr) plmtex("lv", 0.8, (rows - 1 - rr + 0.5) / rows, 1.0, row_labels[rr].c_str());
    plschr(0, 0.9);
    pllab("", "", title.c_str());
    // Colour bar.
    plvpor(0.9, 0.93, 0.26, 0.88);
    plwind(0, 1, lo, hi);
    const int steps = 64;
    for (int s = 0; s < steps; ++s) {
        plcol1(double(s) / (steps - 1));
        const double y0 = lo + (hi - lo) * s / steps, y1 = lo + (hi - lo) * (s + 1) / steps;
        PLFLT x[4] = {0, 0, 1, 1}, y[4] = {y0, y1, y1, y0};
        plfill(4, x, y);
    }
    plcol0(1);
    plbox("bc", 0, 0, "bcmstv", 0, 0);
    plmtex("r", 4.5, 0.5, 0.5, "cosine");
    end(path);
    return fig;
}

}  // namespace interp
