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

  // The kernel on plain numbers and without branches, so that a batch of contacts can
  // vectorise (each clone gives the same bits: no fused multiply-add). law: p.eta > 0.
  // In: the Input's fields and the spring h; out: the Result's, the spring as it is after
  // the step, and sliding as 1 or 0.
  struct Terms {
    double fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, fn, u, hx, hy, hz, sliding;
  };
  [[gnu::always_inline]] static inline Terms kernel(const Params& p, bool law, double nx, double ny, double nz, double delta, double li,
                             double lj, double r_eff, double m_eff, double vix, double viy, double viz, double vjx,
                             double vjy, double vjz, double wix, double wiy, double wiz, double wjx, double wjy,
                             double wjz, double hx, double hy, double hz, double dt) {
    const double hertz = std::sqrt(delta * r_eff);
    // v_r = v_i - v_j - (l_i w_i + l_j w_j) x n
    const double ax = li * wix + lj * wjx, ay = li * wiy + lj * wjy, az = li * wiz + lj * wjz;
    const double vrx = (vix - vjx) - (ay * nz - az * ny), vry = (viy - vjy) - (az * nx - ax * nz),
                 vrz = (viz - vjz) - (ax * ny - ay * nx);
    const double vn_mag = (vrx * nx + vry * ny) + vrz * nz;
    const double vnx = vn_mag * nx, vny = vn_mag * ny, vnz = vn_mag * nz;
    const double vtx = vrx - vnx, vty = vry - vny, vtz = vrz - vnz;

    // The dashpots' coefficients c_n, c_t (force per speed) of the restitution law; the
    // gamma law keeps its own expressions below.
    const double c_n = law ? p.eta * std::sqrt(m_eff * p.kn * hertz) : 0.0;
    const double c_t = p.eta_t_over_n * c_n;
    const double spring = hertz * p.kn * delta, stiff = p.kn * delta, damp_n = m_eff * p.gamma_n;
    const double fnx = law ? spring * nx - c_n * vnx : hertz * (stiff * nx - damp_n * vnx);
    const double fny = law ? spring * ny - c_n * vny : hertz * (stiff * ny - damp_n * vny);
    const double fnz = law ? spring * nz - c_n * vnz : hertz * (stiff * nz - damp_n * vnz);
    const double fn_mag = std::sqrt((fnx * fnx + fny * fny) + fnz * fnz);

    // Keep the spring in the tangent plane as the contact rotates, preserving its length.
    const double h_len = std::sqrt((hx * hx + hy * hy) + hz * hz);
    const double along = (hx * nx + hy * ny) + hz * nz;
    hx -= along * nx, hy -= along * ny, hz -= along * nz;
    const double h_proj = std::sqrt((hx * hx + hy * hy) + hz * hz);
    const double keep = h_len / h_proj;
    const bool turned = h_proj > 0;
    hx = select(turned, hx * keep, hx), hy = select(turned, hy * keep, hy), hz = select(turned, hz * keep, hz);
    hx += vtx * dt, hy += vty * dt, hz += vtz * dt;

    const double kt_h = hertz * p.kt, damp_t = m_eff * p.gamma_t;
    double ftx = law ? -(kt_h * hx + c_t * vtx) : -hertz * (p.kt * hx + damp_t * vtx);
    double fty = law ? -(kt_h * hy + c_t * vty) : -hertz * (p.kt * hy + damp_t * vty);
    double ftz = law ? -(kt_h * hz + c_t * vtz) : -hertz * (p.kt * hz + damp_t * vtz);
    const double ft_mag = std::sqrt((ftx * ftx + fty * fty) + ftz * ftz);
    const double ft_max = p.mu * fn_mag;
    // Slip: scale the force to the cap and the spring to what gives it (as LAMMPS).
    const bool slip = ft_mag > ft_max;
    const double ratio = ft_max / ft_mag;
    ftx = select(slip, ftx * ratio, ftx), fty = select(slip, fty * ratio, fty), ftz = select(slip, ftz * ratio, ftz);
    const double coef = law ? c_t / (hertz * p.kt) : damp_t / p.kt;
    const double dx = coef * vtx, dy = coef * vty, dz = coef * vtz;
    const bool rescale = slip & (p.kt > 0);
    hx = select(rescale, ratio * (hx + dx) - dx, hx);
    hy = select(rescale, ratio * (hy + dy) - dy, hy);
    hz = select(rescale, ratio * (hz + dz) - dz, hz);

    // n x F_t, the torque's lever arms at the contact point.
    const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
    Terms o;
    o.fx = fnx + ftx, o.fy = fny + fty, o.fz = fnz + ftz;
    o.tix = -li * cx, o.tiy = -li * cy, o.tiz = -li * cz;
    o.tjx = -lj * cx, o.tjy = -lj * cy, o.tjz = -lj * cz;
    o.fn = fn_mag;
    o.u = 0.4 * p.kn * hertz * delta * delta + 0.5 * p.kt * hertz * ((hx * hx + hy * hy) + hz * hz);
    o.hx = hx, o.hy = hy, o.hz = hz;
    o.sliding = select(slip, 1.0, 0.0);
    return o;
  }

  // history: tangential spring displacement Delta s (m), updated in place.
  static Result evaluate(const Params& p, const Input& c, Vec3& history, double dt) {
    const Terms o = kernel(p, p.eta > 0, c.n.x(), c.n.y(), c.n.z(), c.delta, c.lever_i, c.lever_j, c.r_eff, c.m_eff,
                           c.v_i.x(), c.v_i.y(), c.v_i.z(), c.v_j.x(), c.v_j.y(), c.v_j.z(), c.w_i.x(), c.w_i.y(),
                           c.w_i.z(), c.w_j.x(), c.w_j.y(), c.w_j.z(), history.x(), history.y(), history.z(), dt);
    history = Vec3(o.hx, o.hy, o.hz);
    return {Vec3(o.fx, o.fy, o.fz), Vec3(o.tix, o.tiy, o.tiz), Vec3(o.tjx, o.tjy, o.tjz), o.fn, o.u, o.sliding > 0};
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
