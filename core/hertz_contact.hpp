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
    // Restitution dashpot (material.restitution): F = eta sqrt(m_eff k_n) (R_eff delta)^(1/4) v_n
    // normally, gamma_t / gamma_n times that tangentially, in place of the gamma dashpots
    // (which are then 0). 0: the gamma dashpots.
    double eta = 0;
    double eta_t_over_n = 0;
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

    // The dashpots' coefficients c_n, c_t (force per speed) of the restitution law; the
    // gamma law keeps its own expressions below.
    const bool law = p.eta > 0;
    const double c_n = law ? p.eta * std::sqrt(c.m_eff * p.kn * hertz) : 0.0;
    const double c_t = p.eta_t_over_n * c_n;
    const Vec3 fn = law ? Vec3(hertz * p.kn * c.delta * c.n - c_n * vn)
                        : Vec3(hertz * (p.kn * c.delta * c.n - c.m_eff * p.gamma_n * vn));
    const double fn_mag = fn.norm();

    // Keep the spring in the tangent plane as the contact rotates, preserving its length.
    const double h_len = history.norm();
    history -= history.dot(c.n) * c.n;
    const double h_proj = history.norm();
    if (h_proj > 0) history *= h_len / h_proj;
    history += vt * dt;

    Vec3 ft = law ? Vec3(-(hertz * p.kt * history + c_t * vt)) : Vec3(-hertz * (p.kt * history + c.m_eff * p.gamma_t * vt));
    const double ft_mag = ft.norm();
    const double ft_max = p.mu * fn_mag;
    bool sliding = false;
    if (ft_mag > ft_max) {
      // Slip: scale the force to the cap and the spring to what gives it (as LAMMPS).
      const double ratio = ft_max / ft_mag;
      ft *= ratio;
      if (p.kt > 0) {
        const Vec3 damp = (law ? c_t / (hertz * p.kt) : c.m_eff * p.gamma_t / p.kt) * vt;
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

  // The eta of Params that gives a head-on impact the coefficient of restitution e, in
  // [0.01, 1]. In units where m_eff = k_n = R_eff = v = 1 the impact is
  // x'' = -x^(3/2) - eta x^(1/4) x' at every speed, so e depends on eta alone; solved by
  // bisection on an RK4 integration of that equation (docs/model.md, Contact).
  static double restitution_eta(double e) {
    if (!(e < 1)) return 0;
    auto bounce = [](double eta) {  // -x' when x is back at 0; 0 if it never comes back
      auto acc = [eta](double x, double u) {
        if (x <= 0) return 0.0;
        const double s = std::sqrt(x);
        return -x * s - eta * std::sqrt(s) * u;
      };
      const double h = 1e-3;  // the contact lasts 3.2 at eta = 0
      double x = 0, u = 1;
      for (int k = 0; k < 200000; ++k) {
        const double k1x = u, k1u = acc(x, u);
        const double k2x = u + 0.5 * h * k1u, k2u = acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
        const double k3x = u + 0.5 * h * k2u, k3u = acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
        const double k4x = u + h * k3u, k4u = acc(x + h * k3x, u + h * k3u);
        const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
        const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
        if (k > 0 && xn <= 0) return -(u + (un - u) * x / (x - xn));
        x = xn, u = un;
      }
      return 0.0;
    };
    double lo = 0, hi = 2;  // e(2) = 0.0019
    for (int it = 0; it < 32; ++it) {  // to 5e-10
      const double mid = 0.5 * (lo + hi);
      (bounce(mid) > e ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }

  // Duration of a head-on Hertz impact at relative speed v (SPEC §5):
  // tau_c = 3.218 (m_eff^2 / (k_n^2 R_eff v))^(1/5), from energy conservation with
  // F = k_n sqrt(R_eff) delta^(3/2).
  static double contact_time(double kn, double r_eff, double m_eff, double v) {
    return 3.218 * std::pow(m_eff * m_eff / (kn * kn * r_eff * v), 0.2);
  }
};

}  // namespace magalign
