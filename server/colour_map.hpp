// The perceptual colour map of the pictures: viridis over [0, 1], and cos phi over [-1, 1]
// on it (-1 dark purple, +1 yellow).
#pragma once

#include <array>

namespace magalign {

using Rgb = std::array<float, 3>;  // sRGB, each 0..1

const std::array<Rgb, 256>& viridis_table();
Rgb viridis(double v);              // v clamped to [0, 1]; the nearest of the 256 entries
Rgb cos_phi_colour(double cos_phi);  // clamped to [-1, 1]

}  // namespace magalign
