#include "reports/figures.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>

#include <plplot.h>

#include "src/core/error.h"

namespace interp::reports {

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

// Distinct line colours (cmap0 indices 4..), set on the current page.
const int kPalette[][3] = {{52, 101, 164}, {204, 0, 0}, {78, 154, 6}, {245, 121, 0}, {117, 80, 123}, {0, 150, 150}, {0, 0, 0}, {85, 87, 83}};

void set_palette() {
    for (int i = 0; i < 8; ++i) plscol0(4 + i, kPalette[i][0], kPalette[i][1], kPalette[i][2]);
}

// The largest magnitude an axis shows: beyond it a span overflows to infinity and PLplot's tick
// arithmetic fails. Readers refuse such values long before (an eval file's heights stay within
// +-100 m); the figures do not rely on them.
constexpr double kAxisLimit = 1e30;

// An axis range PLplot accepts for data seen within [lo, hi] (lo > hi: no data): finite, ordered,
// and wide enough to be told apart at double precision, padded by `pad` of its span on each side.
// A constant series gets a margin relative to its size: +-0.5 around 9e18 is still one number, and
// PLplot, given plwind(x, x), prints "Invalid window limits" and never returns.
void axis_range(double& lo, double& hi, double pad) {
    if (!(lo <= hi)) lo = 0, hi = 1;
    lo = std::clamp(lo, -kAxisLimit, kAxisLimit), hi = std::clamp(hi, -kAxisLimit, kAxisLimit);
    const double size = std::max(std::fabs(lo), std::fabs(hi));
    if (hi - lo < 1e-12 || hi - lo <= 1e-9 * size) {
        const double half = std::max(0.5, 1e-6 * size);
        lo -= half, hi += half;
    }
    const double margin = pad * (hi - lo);
    lo -= margin, hi += margin;
}

bool plottable(double x, double y) { return std::isfinite(x) && std::isfinite(y) && std::fabs(x) <= kAxisLimit && std::fabs(y) <= kAxisLimit; }

// The series' points PLplot can draw: non-finite or out-of-range points are left out (and counted,
// so the figure says so).
std::vector<Series> plottable_series(const std::vector<Series>& series, int64_t& left_out) {
    std::vector<Series> out;
    left_out = 0;
    for (const Series& s : series) {
        Series& kept = out.emplace_back(Series{s.label, {}, {}, s.colour});
        kept.dashed = s.dashed;
        const bool bars = s.lo.size() >= s.y.size() && s.hi.size() >= s.y.size();
        for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
            if (!plottable(s.x[i], s.y[i])) {
                ++left_out;
                continue;
            }
            kept.x.push_back(s.x[i]), kept.y.push_back(s.y[i]);
            if (!bars) continue;
            // A bar end PLplot cannot draw shrinks to the point.
            kept.lo.push_back(plottable(s.x[i], s.lo[i]) ? s.lo[i] : s.y[i]);
            kept.hi.push_back(plottable(s.x[i], s.hi[i]) ? s.hi[i] : s.y[i]);
        }
    }
    return out;
}

// Axis ranges covering every series (of plottable points), x unpadded and y with a margin.
// The finite y values of `also` (reference lines, a range asked for) are covered too; `y_low`
// gets the lowest y covered before the margin.
void ranges(const std::vector<Series>& series, double& x0, double& x1, double& y0, double& y1,
            const std::vector<double>& also = {}, double* y_low = nullptr) {
    x0 = y0 = HUGE_VAL;
    x1 = y1 = -HUGE_VAL;
    for (const auto& s : series)
        for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
            x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
            y0 = std::min(y0, s.y[i]), y1 = std::max(y1, s.y[i]);
            if (i < s.lo.size()) y0 = std::min(y0, s.lo[i]), y1 = std::max(y1, s.hi[i]);
        }
    for (double y : also)
        if (plottable(0, y)) y0 = std::min(y0, y), y1 = std::max(y1, y);
    if (y_low) *y_low = y0;
    axis_range(x0, x1, 0.0);
    axis_range(y0, y1, 0.06);
}

// The y range widened to hold [from, to] where they are given (finite).
void include_range(double& y0, double& y1, double from, double to) {
    if (plottable(0, from)) y0 = std::min(y0, from), y1 = std::max(y1, from);
    if (plottable(0, to)) y0 = std::min(y0, to), y1 = std::max(y1, to);
}

int palette_colour(int colour, size_t position) { return 4 + (colour >= 0 ? colour : static_cast<int>(position)) % 8; }

// Vertical bars from lo to hi at the series' points.
void error_bars(const Series& s) {
    if (s.lo.size() < s.x.size()) return;
    plerry(static_cast<PLINT>(s.x.size()), s.x.data(), s.lo.data(), s.hi.data());
}

// The title, with a note when points were left out.
std::string titled(const std::string& title, int64_t left_out) {
    return left_out ? cat(title, " (", left_out, " non-finite or out-of-range points left out)") : title;
}

// Grid lines, a framed box with ticks and numbers, axis labels and the title, on the current window.
void framed_axes(const std::string& x_label, const std::string& y_label, const std::string& title) {
    plcol0(3);
    plbox("g", 0, 0, "g", 0, 0);
    plcol0(1);
    plbox("bcnst", 0, 0, "bcnstv", 0, 0);
    pllab(x_label.c_str(), y_label.c_str(), title.c_str());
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
    axis_range(lo, hi, 0.0);  // a colour scale PLplot's colour bar accepts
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
            const double v = std::isfinite(values[rr][c]) ? std::clamp(values[rr][c], lo, hi) : lo;
            plcol1((v - lo) / (hi - lo));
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

Figure figure_lines(const std::string& dir, const std::string& file, const std::vector<Series>& given,
                    const std::string& x_label, const std::string& y_label, const std::string& title, const LineExtras& extras) {
    std::lock_guard<std::mutex> lock(plplot_mutex);
    int64_t left_out = 0, right_left_out = 0, references_left_out = 0;
    const std::vector<Series> series = plottable_series(given, left_out);
    const std::vector<Series> right = plottable_series(extras.right, right_left_out);
    std::vector<Series> references;
    for (const Series& r : plottable_series(extras.references, references_left_out))
        if (!r.y.empty()) references.push_back(r);
    // Tall enough for the legend beside the plot: past about 12 entries it would run off the top.
    const int entries = static_cast<int>(series.size() + references.size() + right.size());
    const Figure fig{file, right.empty() ? 760 : 900, std::max(380, 110 + 22 * entries)};
    const std::string path = (std::filesystem::path(dir) / file).string();
    begin(path, fig.width, fig.height);
    set_palette();
    std::vector<double> also = {extras.y_from, extras.y_to};
    for (const Series& r : references) also.push_back(r.y[0]);
    double x0, x1, y0, y1, lowest;
    ranges(series, x0, x1, y0, y1, also, &lowest);
    if (plottable(0, extras.y_from) && extras.y_from <= lowest) y0 = extras.y_from;  // an axis "from 0" starts at 0
    plvpor(right.empty() ? 0.1 : 0.085, right.empty() ? 0.72 : 0.6, 0.14, 0.88);
    plwind(x0, x1, y0, y1);
    framed_axes(x_label, y_label, titled(title, left_out + right_left_out));
    std::vector<PLINT> opts, colours, styles;
    std::vector<PLFLT> widths;
    std::vector<const char*> texts;
    auto legend_entry = [&](const Series& s, int colour, int style) {
        opts.push_back(PL_LEGEND_LINE);
        colours.push_back(colour);
        styles.push_back(style);
        widths.push_back(2.0);
        texts.push_back(s.label.c_str());
    };
    for (size_t i = 0; i < series.size(); ++i) {
        const int colour = palette_colour(series[i].colour, i);
        const int style = series[i].dashed ? 2 : 1;
        plcol0(colour);
        plwidth(2.0);
        pllsty(style);
        const auto& s = series[i];
        plline(static_cast<PLINT>(std::min(s.x.size(), s.y.size())), s.x.data(), s.y.data());
        pllsty(1);
        plwidth(1.0);
        error_bars(s);
        legend_entry(s, colour, style);
    }
    for (size_t i = 0; i < references.size(); ++i) {
        const int colour = palette_colour(references[i].colour, i);
        plcol0(colour);
        pllsty(4);
        plwidth(1.5);
        PLFLT xs[2] = {x0, x1}, ys[2] = {references[i].y[0], references[i].y[0]};
        plline(2, xs, ys);
        legend_entry(references[i], colour, 4);
    }
    pllsty(1);
    if (!right.empty()) {
        double rx0, rx1, r0, r1;
        ranges(right, rx0, rx1, r0, r1);
        r0 = std::min(r0, 0.0);
        r1 += 0.1 * (r1 - r0);  // the largest count clear of the frame
        plwind(x0, x1, r0, r1);
        plcol0(1);
        plwidth(1.0);
        plbox("", 0, 0, "cmstv", 0, 0);
        plmtex("r", 3.2, 0.5, 0.5, extras.right_label.c_str());
        for (size_t i = 0; i < right.size(); ++i) {
            const int colour = palette_colour(right[i].colour, i);
            plcol0(colour);
            pllsty(2);
            plwidth(1.0);
            plline(static_cast<PLINT>(right[i].x.size()), right[i].x.data(), right[i].y.data());
            legend_entry(right[i], colour, 2);
        }
        pllsty(1);
    }
    plwidth(1.0);
    if (!texts.empty()) {
        PLFLT w, h;
        std::vector<PLINT> text_colours(texts.size(), 1);
        pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, PL_POSITION_RIGHT | PL_POSITION_OUTSIDE,
                 right.empty() ? 0.02 : 0.13, 0.0, 0.08, 0, 1, 1, 0, 0, static_cast<PLINT>(texts.size()), opts.data(), 1.0, 0.8, 2.0, 0.0,
                 text_colours.data(), texts.data(), nullptr, nullptr, nullptr, nullptr, colours.data(), styles.data(),
                 widths.data(), nullptr, nullptr, nullptr, nullptr);
    }
    end(path);
    return fig;
}

Figure figure_categories(const std::string& dir, const std::string& file, const std::vector<std::string>& categories,
                         const std::vector<CategoryMark>& given, const std::string& y_label, const std::string& title,
                         double y_from, double y_to, double reference) {
    std::lock_guard<std::mutex> lock(plplot_mutex);
    const int n = std::max<int>(1, static_cast<int>(categories.size()));
    std::vector<CategoryMark> marks;
    int64_t left_out = 0;
    for (CategoryMark m : given) {
        if (m.category < 0 || m.category >= n || !plottable(0, m.y)) {
            ++left_out;
            continue;
        }
        if (!plottable(0, m.lo) || !plottable(0, m.hi)) m.lo = m.hi = m.y;
        marks.push_back(m);
    }
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (const CategoryMark& m : marks) lo = std::min({lo, m.y, m.lo}), hi = std::max({hi, m.y, m.hi});
    include_range(lo, hi, y_from, y_to);
    include_range(lo, hi, reference, reference);
    double y0 = lo, y1 = hi;
    axis_range(y0, y1, 0.08);
    if (plottable(0, y_from) && y_from <= lo) y0 = y_from;
    const Figure fig{file, std::clamp(200 + 110 * n, 520, 1200), 380};
    const std::string path = (std::filesystem::path(dir) / file).string();
    begin(path, fig.width, fig.height);
    set_palette();
    plvpor(0.12, 0.97, 0.2, 0.88);
    plwind(-0.5, n - 0.5, y0, y1);
    plcol0(3);
    plbox("", 0, 0, "g", 0, 0);
    plcol0(1);
    plbox("bc", 0, 0, "bcnstv", 0, 0);
    pllab("", y_label.c_str(), titled(title, left_out).c_str());
    plschr(0, 0.75);
    for (int c = 0; c < static_cast<int>(categories.size()); ++c) plmtex("b", 1.4 + (n > 6 ? 1.1 * (c % 2) : 0.0), (c + 0.5) / n, 0.5, categories[c].c_str());
    plschr(0, 0.9);
    if (plottable(0, reference)) {
        plcol0(1);
        pllsty(3);
        PLFLT xs[2] = {-0.5, n - 0.5}, ys[2] = {reference, reference};
        plline(2, xs, ys);
        pllsty(1);
    }
    std::vector<int> smalls(n, 0);
    for (const CategoryMark& m : marks) {
        // A null distribution's values stand in a column right of the category's main mark, spread a little.
        const double x = m.small ? m.category + 0.22 + 0.025 * ((smalls[m.category]++ % 5) - 2) : m.category;
        PLFLT px = x, py = m.y, plo = m.lo, phi = m.hi;
        plcol0(m.small ? 4 + 7 : palette_colour(m.colour, m.category));  // the palette's last colour is grey
        plwidth(m.small ? 1.0 : 2.0);
        if (plo != phi) plerry(1, &px, &plo, &phi);
        plssym(0, m.small ? 0.9 : 1.6);
        plpoin(1, &px, &py, 17);  // a filled circle
    }
    plwidth(1.0);
    end(path);
    return fig;
}

Figure figure_points(const std::string& dir, const std::string& file, const std::vector<Series>& given,
                     const std::string& x_label, const std::string& y_label, const std::string& title) {
    std::lock_guard<std::mutex> lock(plplot_mutex);
    int64_t left_out = 0;
    const std::vector<Series> points = plottable_series(given, left_out);
    const Figure fig{file, 640, 400};
    const std::string path = (std::filesystem::path(dir) / file).string();
    begin(path, fig.width, fig.height);
    set_palette();
    double x0, x1, y0, y1;
    ranges(points, x0, x1, y0, y1);
    // x padded for the labels; y from 0 (success rates are fractions) to at least 1, with room above.
    double xlo = x0, xhi = x1, ylo = std::min(y0, 0.0), yhi = std::max(y1, 1.0) * 1.08;
    axis_range(xlo, xhi, 0.12);
    axis_range(ylo, yhi, 0.0);
    plvpor(0.12, 0.95, 0.14, 0.88);
    plwind(xlo, xhi, ylo, yhi);
    framed_axes(x_label, y_label, titled(title, left_out));
    for (size_t i = 0; i < points.size(); ++i) {
        if (points[i].x.empty() || points[i].y.empty()) continue;
        plcol0(4 + (points[i].colour >= 0 ? points[i].colour : static_cast<int>(i)) % 8);
        plssym(0, 1.6);
        plpoin(1, points[i].x.data(), points[i].y.data(), 17);  // a filled circle
        // Labels beside the points, alternately above and below, so neighbours do not collide.
        plcol0(1);
        const double dy = (i % 2 ? -0.06 : 0.035) * (yhi - ylo);
        const bool right_half = points[i].x[0] > 0.5 * (x0 + x1);  // labels grow away from the nearer edge
        const double dx = (right_half ? -0.01 : 0.01) * (xhi - xlo);
        plptex(points[i].x[0] + dx, points[i].y[0] + dy, 1, 0, right_half ? 1.0 : 0.0, points[i].label.c_str());
    }
    end(path);
    return fig;
}

}  // namespace interp::reports
