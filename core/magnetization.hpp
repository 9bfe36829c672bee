// How a sphere's moment answers the field at its centre (particles.magnetization and
// particles.anisotropy_field_T; docs/model.md, Magnetisation). Stateless: the moment is the
// minimum of the sphere's magnetic energy
//   E(m) = N mu0 |m|^2 / (2 V)   (demagnetising self-energy; only for demag_limited)
//        + B_A m_perp^2 / (2 m_s) (anisotropy: K V sin^2 theta, K = M_s mu0 H_A / 2)
//        - m . B                  (Zeeman, B the applied field plus the neighbours' dipolar field)
// over the moments the model allows: |m| = m_s (rigid) or |m| <= m_s (demag_limited, a
// multidomain particle whose domain walls move freely along the easy axis), on the easy
// axis (no anisotropy field) or turned out of it by the Stoner-Wohlfarth angle.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "vec.hpp"

namespace magalign {

inline constexpr double kMu0 = 4e-7 * std::numbers::pi;  // T m / A
inline constexpr double kSphereDemag = 1.0 / 3.0;        // demagnetising factor N of a sphere

struct Magnetization {
  bool demag_limited = false;                                    // else |m| = m_s (rigid)
  double anisotropy_field = std::numeric_limits<double>::infinity();  // T, mu0 H_A; infinite: on the easy axis
  // The moments follow the field (either option on); false: today's fixed moments along +-axis.
  bool induced() const { return demag_limited || std::isfinite(anisotropy_field); }
};

struct MomentState {
  Vec3 moment;        // A m^2, world frame
  double energy = 0;  // J: the self- and anisotropy terms of E(m) (not the Zeeman term)
};

namespace magnetization_detail {

// The Stoner-Wohlfarth minimum on the branch whose moment points along +axis: with the field
// b_par along the axis (may be negative) and b_perp >= 0 across it, sin(theta) = u of the
// moment's angle theta from the axis solves B_A u + b_par u / sqrt(1 - u^2) = b_perp on the
// rising part of the left side (dE/dtheta = 0, d2E/dtheta2 > 0). Returns -1 if this branch
// has no minimum (the field lies beyond the astroid). Safeguarded Newton from a fixed start,
// so that the result depends on the field only.
inline double sw_sine(double b_a, double b_par, double b_perp) {
  auto phi = [&](double u) { return b_a * u + b_par * u / std::sqrt(1 - u * u); };
  double lo = 0, hi = 1;
  if (b_par < 0) {
    const double c = std::cbrt(-b_par / b_a);  // cos of the angle where phi peaks
    if (c >= 1) return b_perp > 0 ? -1 : (b_a + b_par > 0 ? 0 : -1);
    hi = std::sqrt(1 - c * c);
    if (phi(hi) < b_perp) return -1;
  } else if (b_par == 0) {
    if (b_perp >= b_a) return 1;
    return b_perp / b_a;
  }
  if (b_perp <= 0) return 0;
  double u = b_par < 0 ? 0 : std::min(b_perp / b_a, 0.5 * (1 + lo));
  for (int it = 0; it < 100; ++it) {
    const double s = std::sqrt(1 - u * u);
    const double g = phi(u) - b_perp;
    if (g == 0) return u;
    if (g < 0) lo = u;
    else hi = u;
    const double dg = b_a + b_par / (s * s * s);
    // Newton's step where it stays in the bracket (its ends included), else bisection.
    double next = dg > 0 ? u - g / dg : 0.5 * (lo + hi);
    if (!(next >= lo && next <= hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - u) <= 1e-15 || hi - lo <= 1e-15) return next;
    u = next;
  }
  return u;
}

}  // namespace magnetization_detail

// The moment of a sphere of saturation moment m_s = sigma * mass and volume V with easy axis
// `axis` (unit) in the field b (T). sign (+1/-1) is the branch of a rigid Stoner-Wohlfarth
// moment (which way along the axis it points); it flips where the field has left that
// branch without a minimum (the astroid's switching field). demag_limited takes the global
// minimum, which has no hysteresis, and leaves sign alone.
inline MomentState equilibrium_moment(const Magnetization& mz, double m_s, double volume, const Vec3& axis,
                                      const Vec3& b, double& sign) {
  const double b_par = b.dot(axis);
  const Vec3 perp = b - b_par * axis;
  const double b_perp = perp.norm();
  const Vec3 across = b_perp > 0 ? Vec3(perp / b_perp) : Vec3::Zero();
  const double b_a = mz.anisotropy_field;
  const bool sw = std::isfinite(b_a);
  if (mz.demag_limited) {
    // Unsaturated: no internal field along the axis, m_par = V b_par / (N mu0); across it the
    // domains turn against anisotropy and demagnetisation, m_perp = m_s b_perp / (B_A + N J_s).
    const double j_s = kMu0 * m_s / volume;
    const double m_par = volume * b_par / (kSphereDemag * kMu0);
    const double m_perp = sw ? m_s * b_perp / (b_a + kSphereDemag * j_s) : 0.0;
    if (m_par * m_par + m_perp * m_perp <= m_s * m_s) {
      const double e_self = kSphereDemag * kMu0 / (2 * volume) * (m_par * m_par + m_perp * m_perp);
      const double e_anis = sw ? b_a * m_perp * m_perp / (2 * m_s) : 0.0;
      return {m_par * axis + m_perp * across, e_self + e_anis};
    }
  }
  // demag_limited, saturated: one domain, on the branch the field's axial part points along.
  double branch = sign;
  if (mz.demag_limited && b_par != 0) branch = b_par > 0 ? 1.0 : -1.0;
  const double e_self = mz.demag_limited ? kSphereDemag * kMu0 * m_s / (2 * volume) * m_s : 0.0;
  if (!sw) return {(branch * m_s) * axis, e_self};
  double u = magnetization_detail::sw_sine(b_a, branch * b_par, b_perp);
  if (u < 0) {  // switched (rigid only): the other branch always has a minimum
    branch = -branch;
    sign = branch;
    u = magnetization_detail::sw_sine(b_a, branch * b_par, b_perp);
  }
  const double c = std::sqrt(std::max(0.0, 1 - u * u));
  return {m_s * ((branch * c) * axis + u * across), e_self + 0.5 * b_a * m_s * u * u};
}

// The dipolar field of a point dipole m at r from it (T): mu0 / (4 pi) (3 r^(r^.m) - m) / r^3.
inline Vec3 dipole_field(const Vec3& r, const Vec3& m) {
  const double r2 = r.squaredNorm();
  const double inv_r3 = 1.0 / (r2 * std::sqrt(r2));
  return (1e-7 * inv_r3) * ((3 * r.dot(m) / r2) * r - m);
}

}  // namespace magalign
