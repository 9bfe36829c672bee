// The texture of a frame as texture analysis shows it (docs/rendering.md, "Pole figures"):
// the easy axes (one per body, axial: a and -a are one axis) in an equal-area (Lambert,
// Schmidt net) projection of the hemisphere about the field, the field at the centre and
// axes square to it on the rim, as a density in multiples of a random distribution
// (m.r.d.); and the same density against the polar angle theta between axis and field.
// Drawn on the CPU (no GL).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "png_writer.hpp"
#include "simulation.hpp"

namespace magalign {

struct PoleFigure {
  // The density on a grid x grid square over the projection disc of radius 1: point (i, j)
  // at x = -1 + 2 i / (grid - 1) (along the azimuth 0 of the projection), y = -1 + 2 j /
  // (grid - 1); NaN outside the disc. Smoothed with an axial kernel of halfwidth_deg (the
  // angle where it falls to half), so that a random distribution reads 1 everywhere.
  int grid = 0;
  double halfwidth_deg = 0;
  std::vector<double> mrd;  // grid * grid, index j * grid + i
  double max_mrd = 0;
  // The density in bins of theta (0 to 90 degrees, equal widths): the fraction of axes in
  // a bin over the fraction a random distribution puts there.
  std::vector<double> theta_deg, theta_mrd;  // bin centres, density
  std::size_t n_axes = 0;
  double alpha = 0;  // the frame's <cos phi> of the moments
  double p2 = 0;     // <(3 cos^2 theta - 1) / 2> of the axes
  double t_s = 0;
  Stage stage = Stage::alignment;
};

// The radius in the projection of an axis at polar angle theta (radians) from the field:
// sqrt(2) sin(theta / 2), 0 at the field, 1 square to it.
double pole_radius(double theta_rad);

// Throws std::invalid_argument for a frame without spheres or a grid below 9 points.
PoleFigure pole_figure(const Frame& frame, int grid = 41, double halfwidth_deg = 10, int theta_bins = 18);

inline constexpr int kMinPoleFigureHeight = 320, kMaxPoleFigureHeight = 2048;  // pixels; the width is twice
// The pole figure with contours at 0.5, 1, 2, 4, 8 ... m.r.d., its colour bar, the frame's
// time, alpha, P2 and axis count, and the theta curve beside it. Throws std::invalid_argument
// for a height out of range.
Image draw_pole_figure(const PoleFigure& figure, int height = 600);

}  // namespace magalign
