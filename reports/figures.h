// PNG figures for reports, drawn with PLplot's cairo PNG driver: axes with units, titles and
// legible DejaVu text. Each function writes one file and returns its size for the HTML.
#pragma once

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
};
Figure figure_lines(const std::string& dir, const std::string& file, const std::vector<Series>& series,
                    const std::string& x_label, const std::string& y_label, const std::string& title);

// Labelled points (one per series, its x[0], y[0]).
Figure figure_points(const std::string& dir, const std::string& file, const std::vector<Series>& points,
                     const std::string& x_label, const std::string& y_label, const std::string& title);

}  // namespace interp::reports
