// 2D drawing on an Image in pixel coordinates (x right, y down, top row first): filled
// rectangles, lines, discs and text in the bitmap font. The legends of the bed pictures
// and the plots of `magalign plot` are drawn with it.
#pragma once

#include <string>

#include "colour_map.hpp"
#include "png_writer.hpp"

namespace magalign {

struct Canvas {
  Image& image;

  // An opaque image of the given size, every pixel `background`.
  static Image blank(int width, int height, const Rgb& background);

  void fill(int x0, int y0, int x1, int y1, const Rgb& c);  // [x0, x1) x [y0, y1), clipped
  // A line `thickness` pixels wide from (x0, y0) to (x1, y1), with round ends.
  void line(double x0, double y0, double x1, double y1, double thickness, const Rgb& c);
  void disc(double cx, double cy, double radius, const Rgb& c);
  // Text with its cap line at y (see bitmap_font.hpp), left edge at x.
  void text(int x, int y, const std::string& utf8, const Rgb& c, int scale);
  Rgb at(int x, int y) const;  // the colour of a pixel (for tests)
};

}  // namespace magalign
