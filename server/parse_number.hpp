// Numbers from text as flags, query parameters and ids give them: all of the text, in a
// range, or nothing. Every caller words its own error, naming the field.
#pragma once

#include <charconv>
#include <cmath>
#include <optional>
#include <string_view>

namespace magalign {

// All of the text as a whole number in [lo, hi].
template <class Int>
std::optional<Int> whole_number_in(std::string_view text, Int lo, Int hi) {
  Int v{};
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || v < lo || v > hi) return std::nullopt;
  return v;
}

// All of the text as a finite number in [lo, hi].
inline std::optional<double> number_in(std::string_view text, double lo, double hi) {
  double v = 0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || !std::isfinite(v) || !(v >= lo && v <= hi))
    return std::nullopt;
  return v;
}

}  // namespace magalign
