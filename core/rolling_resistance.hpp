// Rolling resistance of a contact (material.rolling_friction; docs/model.md, Rolling
// resistance): the spring-dashpot-slider of LAMMPS pair granular "rolling sds" (Luding 2008;
// Wang et al., Particuology 23, 2015, eq. 31 for the rolling velocity). A rolling
// displacement xi, kept in the tangent plane, grows by v_r dt with v_r = R_eff (w_i - w_j) x n;
// the force F_r = -k_r xi - c_r v_r is capped at mu_r |F_n| (the spring then held at the cap,
// as the tangential one), and gives the torques R_eff n x F_r on i and minus that on j (no
// force: it only resists the turning). k_r and c_r scale with the contact as the tangential
// spring and dashpot do. Stateless: xi lives in the caller's state.
#pragma once

#include <cmath>

#include "hertz_contact.hpp"
#include "vec.hpp"

namespace magalign {

struct RollingResistance {
  struct Params {
    double mu = 0;         // mu_r: the torque cap is mu_r R_eff |F_n|; 0: off
    double k_over_kt = 1;  // k_r = k_over_kt k_t sqrt(R_eff delta)
    double c_over_ct = 1;  // c_r = c_over_ct x the tangential dashpot's coefficient
  };
  struct Result {
    Vec3 torque_i;  // torque_j is minus this
    double energy;  // the spring's, k_r xi^2 / 2
  };

  // n: unit normal from j to i; fn: the contact's normal force |F_n|; xi updated in place.
  static Result evaluate(const Params& r, const HertzContact::Params& p, const Vec3& n, double r_eff,
                         double m_eff, double delta, const Vec3& w_i, const Vec3& w_j, double fn, Vec3& xi,
                         double dt) {
    const double hertz = std::sqrt(delta * r_eff);
    const double k = r.k_over_kt * p.kt * hertz;
    const double c = r.c_over_ct * (p.eta > 0 ? p.eta_t_over_n * p.eta * std::sqrt(m_eff * p.kn * hertz)
                                              : hertz * m_eff * p.gamma_t);
    const Vec3 vr = r_eff * (w_i - w_j).cross(n);
    const double len = xi.norm();
    xi -= xi.dot(n) * n;
    const double proj = xi.norm();
    if (proj > 0) xi *= len / proj;
    xi += vr * dt;
    Vec3 f = -(k * xi + c * vr);
    const double cap = r.mu * fn, mag = f.norm();
    if (mag > cap) {
      f *= cap / mag;
      if (k > 0) xi = -(f + c * vr) / k;
    }
    return {r_eff * n.cross(f), 0.5 * k * xi.squaredNorm()};
  }
};

}  // namespace magalign
