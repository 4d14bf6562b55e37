// PNG figures for reports, drawn with PLplot's cairo PNG driver: axes with units, titles and
// legible DejaVu text. Each function writes one file and returns its size for the HTML.
#pragma once

#include <cmath>
#include <string>
#include <vector>

namespace interp::reports {

struct Figure {
    std::string file;  // name within the report folder
    int width = 0, height = 0;
};

// Bars of counts per layer 0..counts.size()-1.
Figure figure_layer_histogram(const std::string& dir, const std::string& file, const std::vector<int>& counts,
                              const std::string& title);

// A rows x cols heat map of values in [lo, hi] with row and column labels and a colour bar.
Figure figure_heatmap(const std::string& dir, const std::string& file, const std::vector<std::vector<double>>& values,
                      const std::vector<std::string>& row_labels, const std::vector<std::string>& col_labels,
                      const std::string& title, double lo, double hi);

// One line per series over a shared x axis, with a legend.
struct Series {
    std::string label;
    std::vector<double> x, y;
    int colour = -1;  // palette index, so one method keeps its colour across figures; -1: by position
    std::vector<double> lo{}, hi{};  // where given (as long as y): a vertical bar from lo to hi at each point
    bool dashed = false;
};

// What a line figure may add: a y range to include (NaN: the data's), horizontal reference lines,
// and series on a second y axis at the right.
struct LineExtras {
    double y_from = NAN, y_to = NAN;  // the y axis covers at least [y_from, y_to] where given
    std::vector<Series> references;   // y[0] each, drawn across as a dotted line, in the legend
    std::vector<Series> right;        // on the right axis, dashed
    std::string right_label;
};
Figure figure_lines(const std::string& dir, const std::string& file, const std::vector<Series>& series,
                    const std::string& x_label, const std::string& y_label, const std::string& title,
                    const LineExtras& extras = {});

// Values per category (a method each) side by side: a mark per value with its interval bar, the
// categories named under the axis. `small` marks (a null distribution's) are grey dots beside the
// category's main mark. `reference` (NaN: none) is drawn across as a dotted line.
struct CategoryMark {
    int category = 0;
    double y = 0, lo = NAN, hi = NAN;
    int colour = -1;
    bool small = false;
};
Figure figure_categories(const std::string& dir, const std::string& file, const std::vector<std::string>& categories,
                         const std::vector<CategoryMark>& marks, const std::string& y_label, const std::string& title,
                         double y_from = NAN, double y_to = NAN, double reference = NAN);

// Labelled points (one per series, its x[0], y[0]).
Figure figure_points(const std::string& dir, const std::string& file, const std::vector<Series>& points,
                     const std::string& x_label, const std::string& y_label, const std::string& title);

}  // namespace interp::reports
