// PNG encoding of the rendered pictures, to memory (libpng), for files and HTTP answers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace magalign {

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // (height x width x 4), top row first
};

// An 8-bit RGB PNG of an opaque image (alpha dropped), every row with the Up filter.
// level: zlib 0 (none) ... 9 (best). Level 3 with Up encodes a 1024 x 1024 picture of
// the bed about 3.5 times faster than libpng's defaults (level 6, adaptive filters), for
// files 7 % larger (docs/PERFORMANCE.md). Throws std::runtime_error if libpng fails or the
// image is malformed.
std::string encode_png(const Image& image, int level = 3);

}  // namespace magalign
