#include "canvas.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "bitmap_font.hpp"

namespace magalign {
namespace {

std::uint8_t byte(float v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255)); }

}  // namespace

Image Canvas::blank(int width, int height, const Rgb& background) {
  Image img;
  img.width = width, img.height = height;
  img.rgba.resize(static_cast<std::size_t>(width) * height * 4, 255);
  Canvas{img}.fill(0, 0, width, height, background);
  return img;
}

void Canvas::fill(int x0, int y0, int x1, int y1, const Rgb& c) {
  x0 = std::max(x0, 0), y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width), y1 = std::min(y1, image.height);
  const std::uint8_t rgb[3] = {byte(c[0]), byte(c[1]), byte(c[2])};
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) std::memcpy(&image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4], rgb, 3);
}

void Canvas::line(double x0, double y0, double x1, double y1, double thickness, const Rgb& c) {
  // Every pixel whose centre lies within thickness/2 of the segment.
  const double r = std::max(thickness, 1.0) / 2;
  const int px0 = static_cast<int>(std::floor(std::min(x0, x1) - r)), px1 = static_cast<int>(std::ceil(std::max(x0, x1) + r));
  const int py0 = static_cast<int>(std::floor(std::min(y0, y1) - r)), py1 = static_cast<int>(std::ceil(std::max(y0, y1) + r));
  const double dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
  const std::uint8_t rgb[3] = {byte(c[0]), byte(c[1]), byte(c[2])};
  for (int y = std::max(py0, 0); y <= std::min(py1, image.height - 1); ++y)
    for (int x = std::max(px0, 0); x <= std::min(px1, image.width - 1); ++x) {
      const double cx = x + 0.5, cy = y + 0.5;
      const double s = len2 > 0 ? std::clamp(((cx - x0) * dx + (cy - y0) * dy) / len2, 0.0, 1.0) : 0.0;
      const double ex = cx - (x0 + s * dx), ey = cy - (y0 + s * dy);
      if (ex * ex + ey * ey <= r * r)
        std::memcpy(&image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4], rgb, 3);
    }
}

void Canvas::disc(double cx, double cy, double radius, const Rgb& c) { line(cx, cy, cx, cy, 2 * radius, c); }

void Canvas::text(int x, int y, const std::string& utf8, const Rgb& c, int scale) {
  for (char32_t ch : decode_utf8(utf8)) {
    const Glyph& g = glyph(ch);
    for (int row = 0; row < kGlyphRows; ++row)
      for (int col = 0; col < 5; ++col)
        if (g[row] & (1u << (4 - col)))
          fill(x + col * scale, y + row * scale, x + (col + 1) * scale, y + (row + 1) * scale, c);
    x += 6 * scale;
  }
}

Rgb Canvas::at(int x, int y) const {
  const std::uint8_t* p = &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
  return {p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f};
}

}  // namespace magalign
