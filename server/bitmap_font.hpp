// A tiny 5 x 7 pixel font for the legend of the pictures (no font library): ASCII letters,
// digits and punctuation, and the Greek alpha, phi and mu.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace magalign {

// Rows top to bottom (7 above the base line, 2 for descenders); bit 4 is the leftmost of
// the 5 columns.
inline constexpr int kGlyphRows = 9;
using Glyph = std::array<std::uint8_t, kGlyphRows>;

// The glyph of a code point; an empty box for one the font lacks.
const Glyph& glyph(char32_t c);
// Code points of UTF-8 text; a byte that starts no valid sequence becomes U+FFFD.
std::u32string decode_utf8(std::string_view utf8);

// Pixels: each glyph advances 6 * scale; a line is 11 * scale high. Text placed at y has
// its cap line at y and its base line at y + 7 * scale.
int text_width(std::string_view utf8, int scale);
inline int text_line_height(int scale) { return 11 * scale; }

}  // namespace magalign
