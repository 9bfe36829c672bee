// The small fixed-size types the engine uses everywhere.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <bit>
#include <cstdint>

namespace magalign {
using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

// a if pick, else b, chosen by their bits: a choice without a branch, so that a loop of the
// kernels' that makes one still vectorises (a conditional floating-point expression does not).
[[gnu::always_inline]] inline double select(bool pick, double a, double b) {
  const std::uint64_t mask = -static_cast<std::uint64_t>(pick);
  return std::bit_cast<double>((std::bit_cast<std::uint64_t>(a) & mask) | (std::bit_cast<std::uint64_t>(b) & ~mask));
}
}  // namespace magalign
