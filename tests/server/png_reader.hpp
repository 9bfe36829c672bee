// Tests read PNGs back with libpng (the renderer's tests and the daemon's end-to-end
// tests of its pictures).
#pragma once

#include <png.h>

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace png_reader {

// Reads a PNG back with libpng: size, colour type and the pixels.
struct DecodedPng {
  int width = 0, height = 0, colour_type = -1, bit_depth = 0;
  std::vector<std::uint8_t> rgb;
};

inline DecodedPng decode_png(const std::string& bytes) {
  DecodedPng out;
  if (bytes.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0)
    throw std::runtime_error("no PNG signature");
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  struct Source {
    const std::string* b;
    std::size_t pos;
  } src{&bytes, 0};
  std::vector<png_bytep> rows;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw std::runtime_error("libpng could not read it");
  }
  png_set_read_fn(png, &src, [](png_structp p, png_bytep data, png_size_t n) {
    auto* s = static_cast<Source*>(png_get_io_ptr(p));
    if (s->pos + n > s->b->size()) png_error(p, "read past the end");
    std::memcpy(data, s->b->data() + s->pos, n);
    s->pos += n;
  });
  png_read_info(png, info);
  out.width = static_cast<int>(png_get_image_width(png, info));
  out.height = static_cast<int>(png_get_image_height(png, info));
  out.colour_type = png_get_color_type(png, info);
  out.bit_depth = png_get_bit_depth(png, info);
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  for (int y = 0; y < out.height; ++y) rows.push_back(out.rgb.data() + static_cast<std::size_t>(y) * out.width * 3);
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return out;
}

}  // namespace png_reader
