// Reads what a picture of the bed shows back from its pixels, so the tests of snapshots,
// render.png and `magalign render` check the content and not only that it is a PNG
// (docs/rendering.md, "What a picture shows").
//
// A sphere's pixel is k c + s (1, 1, 1): c the sphere's colour (cos phi on viridis), k its
// diffuse shading (0.32 to 1) and s its highlight, or, where anti-aliasing blends its edge
// into the white background or a grey container edge, that share of white or grey. So a
// pixel is read by its hue: the map entry c whose plane {k c + s (1, 1, 1), k > 0} it lies
// nearest. Greys (background, edges, text) have no hue, and the red of the field arrow lies
// far from every entry. The colour bar draws the entries unshaded, one per row over half
// the picture's height, which no shaded sphere does: a column with that many unshaded
// entries starts the legend strip, and the strip is left out.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "colour_map.hpp"
#include "png_reader.hpp"

namespace picture_pixels {

inline constexpr int kEntries = 256;

// The cos phi an entry of the map stands for (cos_phi_colour: entry lround(255 (cos phi + 1) / 2)).
inline double entry_cos_phi(int entry) { return 2.0 * entry / (kEntries - 1) - 1; }

struct SphereColours {
  std::array<long, kEntries> pixels_per_entry{};
  long sphere_pixels = 0;  // pixels read as a shaded map colour
  int legend_x = -1;       // the first column of the colour bar; -1: no colour bar

  double mean_cos_phi() const {
    double sum = 0;
    for (int i = 0; i < kEntries; ++i) sum += pixels_per_entry[i] * entry_cos_phi(i);
    return sphere_pixels > 0 ? sum / sphere_pixels : std::numeric_limits<double>::quiet_NaN();
  }
  // The share of the sphere pixels whose cos phi is at least this.
  double share_at_least(double cos_phi) const {
    long n = 0;
    for (int i = 0; i < kEntries; ++i)
      if (entry_cos_phi(i) >= cos_phi - 1e-9) n += pixels_per_entry[i];
    return sphere_pixels > 0 ? static_cast<double>(n) / sphere_pixels : 0;
  }
  // For failure messages: the pixel count, the mean and the shares in tenths of cos phi.
  std::string describe() const {
    std::ostringstream s;
    s << sphere_pixels << " sphere pixels, mean cos phi " << mean_cos_phi() << ", legend from x = " << legend_x
      << "; in 20 bins of cos phi from -1 to 1:";
    std::array<long, 20> tenth{};
    for (int i = 0; i < kEntries; ++i)
      tenth[std::min(19, static_cast<int>((entry_cos_phi(i) + 1) * 10))] += pixels_per_entry[i];
    for (long n : tenth) s << ' ' << n;
    return s.str();
  }
};

class MapReader {
 public:
  MapReader() {
    const auto& table = magalign::viridis_table();
    for (int i = 0; i < kEntries; ++i) {
      const auto& c = table[i];
      const double m = (c[0] + c[1] + c[2]) / 3;
      const std::array<double, 3> h = {c[0] - m, c[1] - m, c[2] - m};
      const double n = std::sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
      for (int k = 0; k < 3; ++k) {
        hue_[i][k] = h[k] / n;
        bytes_[i][k] = static_cast<int>(std::lround(c[k] * 255));
      }
    }
  }

  // The entry the pixel is a shaded copy of, or -1 when it is none.
  int entry_of(const std::uint8_t* rgb) const {
    const double p[3] = {rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0};
    const double m = (p[0] + p[1] + p[2]) / 3;
    const double q[3] = {p[0] - m, p[1] - m, p[2] - m};
    const double q2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
    if (q2 < kMinChroma * kMinChroma) return -1;
    int best = -1;
    double best_r2 = kMaxOffPlane * kMaxOffPlane;
    for (int i = 0; i < kEntries; ++i) {
      const double along = q[0] * hue_[i][0] + q[1] * hue_[i][1] + q[2] * hue_[i][2];
      if (along <= 0) continue;
      const double r2 = q2 - along * along;  // squared distance from the entry's plane
      if (r2 < best_r2) best_r2 = r2, best = i;
    }
    return best;
  }

  // The pixel is the entry itself, unshaded (up to rounding): what the colour bar draws.
  bool is_unshaded(const std::uint8_t* rgb, int entry) const {
    for (int k = 0; k < 3; ++k)
      if (std::abs(rgb[k] - bytes_[entry][k]) > 1) return false;
    return true;
  }

 private:
  // A pixel this far from grey has a hue (0..1 units; white blended into half a teal sphere
  // keeps about 0.15); one within this of an entry's plane is read as that entry.
  static constexpr double kMinChroma = 0.06, kMaxOffPlane = 0.02;
  std::array<std::array<double, 3>, kEntries> hue_{};  // unit, the entry less its grey part
  std::array<std::array<int, 3>, kEntries> bytes_{};
};

inline SphereColours read_spheres(const png_reader::DecodedPng& png) {
  static const MapReader reader;
  const int w = png.width, h = png.height;
  std::vector<int> entry(static_cast<std::size_t>(w) * h);
  std::vector<int> unshaded_per_column(w);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const std::uint8_t* rgb = &png.rgb[3 * i];
      entry[i] = reader.entry_of(rgb);
      if (entry[i] < 0) continue;
      for (int e = std::max(0, entry[i] - 1); e <= std::min(kEntries - 1, entry[i] + 1); ++e)
        if (reader.is_unshaded(rgb, e)) {
          ++unshaded_per_column[x];
          break;
        }
    }
  SphereColours out;
  for (int x = 0; x < w && out.legend_x < 0; ++x)
    if (unshaded_per_column[x] >= h / 4) out.legend_x = x;
  const int x_end = out.legend_x < 0 ? w : out.legend_x;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < x_end; ++x) {
      const int e = entry[static_cast<std::size_t>(y) * w + x];
      if (e < 0) continue;
      ++out.pixels_per_entry[e];
      ++out.sphere_pixels;
    }
  return out;
}

inline SphereColours read_spheres(const std::string& png_bytes) {
  return read_spheres(png_reader::decode_png(png_bytes));
}

// How many pixels two pictures of one size differ in (all of them when the sizes differ).
inline long differing_pixels(const png_reader::DecodedPng& a, const png_reader::DecodedPng& b) {
  if (a.width != b.width || a.height != b.height) return std::max<long>(1, static_cast<long>(a.width) * a.height);
  long n = 0;
  for (std::size_t i = 0; i + 2 < a.rgb.size(); i += 3)
    if (a.rgb[i] != b.rgb[i] || a.rgb[i + 1] != b.rgb[i + 1] || a.rgb[i + 2] != b.rgb[i + 2]) ++n;
  return n;
}

}  // namespace picture_pixels
