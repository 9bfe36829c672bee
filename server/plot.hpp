// Line plots as PNG, drawn on the CPU (no GL): the figures of docs/RESULTS.md and what
// `magalign plot` makes from series.csv and sweep.csv files. Curves with optional
// markers and error bars, linear or logarithmic axes with "nice" ticks, a legend.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "png_writer.hpp"

namespace magalign {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
  std::vector<double> err;  // empty, or one ± half-length per point (drawn as error bars)
};

inline constexpr int kMinPlotSide = 320, kMaxPlotSide = 4096;  // pixels

struct PlotOptions {
  int width = 1200, height = 800;  // kMinPlotSide ... kMaxPlotSide
  std::string title, x_label, y_label;
  bool log_x = false;
  std::optional<double> y_min, y_max;  // the data's range (with a margin) when not given
  std::optional<bool> markers;         // default: when a curve has at most 40 points or error bars
};

// Where the data lands in the picture: pixel centres of data coordinates.
struct PlotArea {
  int left = 0, top = 0, right = 0, bottom = 0;  // the axes box, pixels
  double x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;  // the data range it spans (x in log10 when log_x)
  bool log_x = false;
  double px(double x) const;
  double py(double y) const;
};

struct Plot {
  Image image;
  PlotArea area;
};

// Throws std::invalid_argument naming the problem: no curve with a finite point, a size
// out of range, y_min >= y_max, x <= 0 on a log axis, arrays of different lengths.
// Points with a non-finite x or y are left out (a gap in the curve).
Plot draw_plot(const std::vector<PlotSeries>& series, const PlotOptions& options);

// The colour of the i-th curve (a palette for colour-blind readers, repeating after 8).
std::array<float, 3> plot_colour(std::size_t i);

}  // namespace magalign
