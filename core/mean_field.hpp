// The demagnetising mean field of the bed beyond the dipole cutoff (alignment.mean_field;
// docs/model.md, Mean field beyond the cutoff). The bed is taken as a uniformly magnetised
// rectangular prism, M = (sum of moments) / V. The field of all dipoles outside a sphere of
// radius r_c around a moment inside it is the Lorentz cavity field
//   B_mf = mu0 (1/3 I - N) M
// (N the prism's magnetometric demagnetising tensor, diagonal for a prism along the axes;
// the 1/3 is the cavity's, whose inside the pair sum does explicitly). Its energy
//   E_mf = -(V mu0 / 2) M . (1/3 I - N) M = -1/2 sum_i m_i . B_mf
// is a function of the moments only (V and N fixed), so dE_mf/dm_i = -B_mf: the torque on
// moment i is m_i x B_mf, and there is no force.
#pragma once

#include <cmath>
#include <numbers>

#include "magnetization.hpp"
#include "vec.hpp"

namespace magalign {

// Aharoni, J. Appl. Phys. 83, 3432 (1998), eq. (1): the magnetometric demagnetising factor
// along z of the prism -a <= x <= a, -b <= y <= b, -c <= z <= c (half sides, all > 0). The
// ratios (r - a) / (r + a) of the paper are written (b^2 + c^2) / (r + a)^2, and likewise,
// so that a thin plate or a long rod loses no digits to the differences.
inline double prism_demag_z(double a, double b, double c) {
  const double a2 = a * a, b2 = b * b, c2 = c * c;
  const double r = std::sqrt(a2 + b2 + c2);
  const double r_ab = std::sqrt(a2 + b2), r_bc = std::sqrt(b2 + c2), r_ac = std::sqrt(a2 + c2);
  const double abc = a * b * c;
  // ln((r - u) / (r + u)) = ln(r^2 - u^2) - 2 ln(r + u)
  auto ln_ratio = [](double r_, double u, double rest2) { return std::log(rest2) - 2 * std::log(r_ + u); };
  const double pi_n = (b2 - c2) / (2 * b * c) * ln_ratio(r, a, b2 + c2) +
                      (a2 - c2) / (2 * a * c) * ln_ratio(r, b, a2 + c2) -
                      b / (2 * c) * ln_ratio(r_ab, a, b2) - a / (2 * c) * ln_ratio(r_ab, b, a2) +
                      c / (2 * a) * ln_ratio(r_bc, b, c2) + c / (2 * b) * ln_ratio(r_ac, a, c2) +
                      2 * std::atan2(a * b, c * r) + (a2 * a + b2 * b - 2 * c2 * c) / (3 * abc) +
                      (a2 + b2 - 2 * c2) / (3 * abc) * r + c / (a * b) * (r_ac + r_bc) -
                      (r_ab * r_ab * r_ab + r_bc * r_bc * r_bc + r_ac * r_ac * r_ac) / (3 * abc);
  return pi_n / std::numbers::pi;
}

// The three factors (N_x, N_y, N_z) of a prism of side lengths lx, ly, lz (any unit), by
// turning the axis of interest into z; N_x + N_y + N_z = 1.
inline Vec3 prism_demag_factors(double lx, double ly, double lz) {
  const double a = 0.5 * lx, b = 0.5 * ly, c = 0.5 * lz;
  return {prism_demag_z(b, c, a), prism_demag_z(c, a, b), prism_demag_z(a, b, c)};
}

struct BoxMeanField {
  struct Params {
    Vec3 demag = Vec3::Zero();     // N_x, N_y, N_z of the bed's prism
    Vec3 coupling = Vec3::Zero();  // mu0 (1/3 - N_k) / V, T / (A m^2): B_mf,k = coupling_k S_k
    double volume = 0;             // m^3, V of the prism
  };

  // The bed as the prism lx x ly x lz (m).
  static Params of_prism(double lx, double ly, double lz) {
    Params p;
    p.demag = prism_demag_factors(lx, ly, lz);
    p.volume = lx * ly * lz;
    p.coupling = (kMu0 / p.volume) * (Vec3::Constant(1.0 / 3.0) - p.demag);
    return p;
  }

  // B_mf (T) of the moments whose sum is moment_sum (A m^2).
  static Vec3 field(const Params& p, const Vec3& moment_sum) { return p.coupling.cwiseProduct(moment_sum); }
  // E_mf (J) of the same: -1/2 S . B_mf.
  static double energy(const Params& p, const Vec3& moment_sum) { return -0.5 * moment_sum.dot(field(p, moment_sum)); }
};

}  // namespace magalign
