// Hertz contact with tangential history and the Coulomb cap: SPEC §4, paper eq. 6, in the
// form of LAMMPS gran/hertz/history. Stateless: the tangential spring lives in the caller's
// state and is passed in. Used for sphere-sphere and sphere-wall contacts alike (a wall is a
// partner with infinite mass and radius: m_eff = m_i, R_eff = R_i, lever_j = 0).
#pragma once

#include <algorithm>
#include <cmath>

#include "vec.hpp"

namespace magalign {

struct HertzContact {
  struct Params {
    double kn = 0;       // Pa (force / area): F_n = sqrt(delta R_eff) k_n delta
    double kt = 0;       // Pa
    double gamma_n = 0;  // 1/(s m)
    double gamma_t = 0;  // 1/(s m)
    double mu = 0;       // Coulomb friction coefficient
  };

  // Geometry and kinematics of one contact. n is the unit normal from j to i.
  // lever_i, lever_j: distances from the centres to the contact point. We put the contact
  // point at the middle of the overlap (R - delta/2), which makes the contact torques
  // conserve angular momentum exactly (docs/model.md).
  struct Input {
    Vec3 n;
    double delta;  // overlap, > 0
    double lever_i, lever_j;
    double r_eff, m_eff;
    Vec3 v_i, v_j, w_i, w_j;
  };

  struct Result {
    Vec3 force;     // on i; j gets -force
    Vec3 torque_i;  // about i's centre
    Vec3 torque_j;  // about j's centre
    double normal_force;  // |F_n|
    double energy;        // elastic: Hertz normal (2/5) k_n sqrt(R) delta^5/2 + tangential spring
    bool sliding;
  };

  // history: tangential spring displacement Delta s (m), updated in place.
  static Result evaluate(const Params& p, const Input& c, Vec3& history, double dt) {
    const double hertz = std::sqrt(c.delta * c.r_eff);
    const Vec3 vr = c.v_i - c.v_j - (c.lever_i * c.w_i + c.lever_j * c.w_j).cross(c.n);
    const double vn_mag = vr.dot(c.n);
    const Vec3 vn = vn_mag * c.n;
    const Vec3 vt = vr - vn;

    const Vec3 fn = hertz * (p.kn * c.delta * c.n - c.m_eff * p.gamma_n * vn);
    const double fn_mag = fn.norm();

    // Keep the spring in the tangent plane as the contact rotates, preserving its length.
    const double h_len = history.norm();
    history -= history.dot(c.n) * c.n;
    const double h_proj = history.norm();
    if (h_proj > 0) history *= h_len / h_proj;
    history += vt * dt;

    Vec3 ft = -hertz * (p.kt * history + c.m_eff * p.gamma_t * vt);
    const double ft_mag = ft.norm();
    const double ft_max = p.mu * fn_mag;
    bool sliding = false;
    if (ft_mag > ft_max) {
      // Slip: scale the force to the cap and the spring to what gives it (as LAMMPS).
      const double ratio = ft_max / ft_mag;
      ft *= ratio;
      if (p.kt > 0) {
        const Vec3 damp = (c.m_eff * p.gamma_t / p.kt) * vt;
        history = ratio * (history + damp) - damp;
      }
      sliding = true;
    }

    Result res;
    res.force = fn + ft;
    const Vec3 nxft = c.n.cross(ft);
    res.torque_i = -c.lever_i * nxft;
    res.torque_j = -c.lever_j * nxft;
    res.normal_force = fn_mag;
    res.energy = 0.4 * p.kn * hertz * c.delta * c.delta +
                 0.5 * p.kt * hertz * history.squaredNorm();
    res.sliding = sliding;
    return res;
  }

  // A contact at rest under a normal load (N): its overlap, from load = k_n sqrt(R_eff)
  // delta^(3/2), and the linearised stiffness there, d load / d delta = 1.5 k_n sqrt(R_eff delta).
  struct Resting {
    double overlap, stiffness;
  };
  static Resting at_rest(double kn, double r_eff, double load) {
    const double delta = std::pow(load / (kn * std::sqrt(r_eff)), 2.0 / 3.0);
    return {delta, 1.5 * kn * std::sqrt(r_eff * delta)};
  }

  // Duration of a head-on Hertz impact at relative speed v (SPEC §5):
  // tau_c = 3.218 (m_eff^2 / (k_n^2 R_eff v))^(1/5), from energy conservation with
  // F = k_n sqrt(R_eff) delta^(3/2).
  static double contact_time(double kn, double r_eff, double m_eff, double v) {
    return 3.218 * std::pow(m_eff * m_eff / (kn * kn * r_eff * v), 0.2);
  }
};

}  // namespace magalign
