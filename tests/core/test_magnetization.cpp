// The induced moments (core/magnetization.hpp; docs/model.md, Magnetisation) against their
// closed forms: the demagnetisation-limited M(H) of a sphere, the Stoner-Wohlfarth angle
// and astroid, the body torque as -dE/dpsi, the energy of two moving spheres, and two
// spheres head to tail below saturation by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "engine.hpp"
#include "magnetization.hpp"
#include "model.hpp"
#include "observables.hpp"
#include "free_spheres.hpp"

namespace magalign {
namespace {

constexpr double kD = 1e-6;
constexpr double kPi = std::numbers::pi;

// Table 1: sigma = 148.6 A m^2/kg, rho = 7500 kg/m^3, a 1 um sphere.
constexpr double kVolume = kPi / 6 * kD * kD * kD;
constexpr double kMs = 148.6 * 7500 * kVolume;  // A m^2
constexpr double kJs = kMu0 * 148.6 * 7500;      // T, 1.40

Magnetization demag(double b_a = INFINITY) { return {true, b_a}; }
Magnetization rigid_sw(double b_a) { return {false, b_a}; }

// A field of b tesla at angle psi from +z, in the x-z plane; easy axis +z.
Vec3 field_at_angle(double b, double psi) { return b * Vec3(std::sin(psi), 0, std::cos(psi)); }

// The energy of a moment on the circle |m| = m_s at angle theta from the axis in the x-z
// plane: the Stoner-Wohlfarth energy over m_s, by brute force.
double sw_energy(double b_a, const Vec3& b, double theta) {
  return 0.5 * b_a * std::sin(theta) * std::sin(theta) - (b.z() * std::cos(theta) + b.x() * std::sin(theta));
}

// Below mu0 M_s / 3 along the axis the moment is V B / (N mu0) = 3 V B / mu0 and grows with
// the field; above it it is m_s; off the axis only the axial part of the field counts.
TEST(DemagLimited, MomentFollowsTheInternalFieldUpToSaturation) {
  const Vec3 axis(0, 0, 1);
  for (double b : {0.01, 0.1, 0.3, 0.45, 0.5, 1.0, 3.0}) {
    for (double psi : {0.0, 0.5, 1.2, 2.5}) {
      double sign = 1;
      const Vec3 field = field_at_angle(b, psi);
      const MomentState got = equilibrium_moment(demag(), kMs, kVolume, axis, field, sign);
      const double want = std::clamp(3 * kVolume * field.z() / kMu0, -kMs, kMs);
      EXPECT_NEAR(got.moment.z(), want, 1e-12 * kMs) << "B " << b << " psi " << psi;
      EXPECT_EQ(got.moment.x(), 0);
      EXPECT_EQ(got.moment.y(), 0);
    }
  }
  // Saturation at B = J_s / 3 (0.467 T for Table 1).
  double sign = 1;
  EXPECT_NEAR(equilibrium_moment(demag(), kMs, kVolume, axis, Vec3(0, 0, kJs / 3 * 0.999), sign).moment.z(),
              0.999 * kMs, 1e-9 * kMs);
  EXPECT_EQ(equilibrium_moment(demag(), kMs, kVolume, axis, Vec3(0, 0, kJs / 3 * 1.001), sign).moment.z(), kMs);
  // A field against the axis: the moment points against it too (no hysteresis).
  EXPECT_NEAR(equilibrium_moment(demag(), kMs, kVolume, axis, Vec3(0, 0, -0.1), sign).moment.z(),
              -3 * kVolume * 0.1 / kMu0, 1e-12 * kMs);
}

// A rigid moment with an anisotropy field: the angle from the easy axis is the minimum of
// E = (B_A / 2) sin^2 theta - B . m^ on its branch. Across the axis, sin theta = B / B_A
// (saturating at B_A); at any angle, the brute-force minimum over theta.
TEST(StonerWohlfarth, EquilibriumAngleIsTheEnergyMinimum) {
  const double b_a = 7.5;
  const Vec3 axis(0, 0, 1);
  for (double b : {0.1, 1.0, 3.0, 7.0, 8.0}) {
    double sign = 1;
    const Vec3 m = equilibrium_moment(rigid_sw(b_a), kMs, kVolume, axis, Vec3(b, 0, 0), sign).moment / kMs;
    EXPECT_NEAR(m.x(), std::min(1.0, b / b_a), 1e-12) << b;
    EXPECT_NEAR(m.norm(), 1.0, 1e-12);
  }
  for (double b : {0.05, 0.5, 2.0, 5.0}) {
    for (double psi : {0.3, 1.0, 1.5, 2.0, 2.8}) {
      const Vec3 field = field_at_angle(b, psi);
      double sign = 1;
      const Vec3 m = equilibrium_moment(rigid_sw(b_a), kMs, kVolume, axis, field, sign).moment / kMs;
      const double theta = std::atan2(m.x(), m.z());
      // The local minimum of the + branch by a fine scan from theta = 0 downhill.
      double best = 0, e = sw_energy(b_a, field, 0);
      for (double t = 1e-6; t < kPi; t += 1e-6) {
        const double et = sw_energy(b_a, field, t);
        if (et > e) break;
        best = t, e = et;
      }
      if (sign > 0) {
        EXPECT_NEAR(theta, best, 2e-6) << "B " << b << " psi " << psi;
      }
      // dE/dtheta = 0 at the returned angle.
      const double g = b_a * std::sin(theta) * std::cos(theta) + field.z() * std::sin(theta) - field.x() * std::cos(theta);
      EXPECT_NEAR(g, 0, 1e-12 * (b_a + b)) << "B " << b << " psi " << psi;
    }
  }
}

// The astroid: a moment on the + branch in a field at angle psi against it keeps its branch
// below the switching field h_sw = B_A / (cos^(2/3) psi + sin^(2/3) psi)^(3/2) and flips
// above it.
TEST(StonerWohlfarth, SwitchesAtTheAstroid) {
  const double b_a = 7.5;
  const Vec3 axis(0, 0, 1);
  for (double psi : {0.05, 0.3, kPi / 4, 1.2, 1.5}) {
    const double c = std::cos(psi), s = std::sin(psi);
    const double h_sw = b_a / std::pow(std::cbrt(c * c) + std::cbrt(s * s), 1.5);
    for (double f : {0.999, 1.001}) {
      double sign = 1;
      const Vec3 field = f * h_sw * Vec3(s, 0, -c);  // psi from -z
      const Vec3 m = equilibrium_moment(rigid_sw(b_a), kMs, kVolume, axis, field, sign).moment;
      EXPECT_EQ(sign, f < 1 ? 1.0 : -1.0) << "psi " << psi << " at " << f << " h_sw";
      EXPECT_EQ(m.z() > 0, f < 1) << "psi " << psi;
    }
  }
}

// Multidomain with anisotropy: unsaturated, m_par = 3 V B_par / mu0 and m_perp = m_s B_perp /
// (B_A + J_s / 3); saturated, the global Stoner-Wohlfarth minimum (the branch along B_par).
TEST(DemagLimited, WithAnisotropyTurnsTheDomainsAcross) {
  const double b_a = 7.5;
  const Vec3 axis(0, 0, 1);
  double sign = 1;
  const Vec3 field(0.2, 0, 0.1);
  const Vec3 m = equilibrium_moment(demag(b_a), kMs, kVolume, axis, field, sign).moment;
  EXPECT_NEAR(m.z(), 3 * kVolume * 0.1 / kMu0, 1e-12 * kMs);
  EXPECT_NEAR(m.x(), kMs * 0.2 / (b_a + kJs / 3), 1e-12 * kMs);
  // Saturated against the branch: the moment takes the field's side at once.
  sign = 1;
  const Vec3 strong = field_at_angle(2.0, 2.0);
  const Vec3 ms = equilibrium_moment(demag(b_a), kMs, kVolume, axis, strong, sign).moment;
  EXPECT_LT(ms.z(), 0);
  EXPECT_NEAR(ms.norm(), kMs, 1e-12 * kMs);
}

// One sphere in a box with no walls in reach, no gravity, easy axis at angle psi from the
// field: the engine's torque on the body against -dE/dpsi of its Zeeman and internal energy,
// the moment re-solved at each orientation.
Model one_sphere(const Magnetization& mz, double b) {
  Spec spec;
  spec.particles.count = 1;
  spec.alignment.field_T = b;
  Model m = free_model(spec);
  m.magnetization = mz;
  return m;
}

double energy_at(const Model& m, double psi, Vec3* torque = nullptr) {
  State s = state_at_rest(m, {Vec3::Constant(50 * kD)},
                          {Quat(Eigen::AngleAxisd(psi, Vec3::UnitY()))});
  Engine e(m, s, true, true);
  StageTimes times;
  EXPECT_EQ(e.compute_forces(1e-12, times), "");
  if (torque) *torque = e.state().tau[0];
  return e.state().stats.e_zeeman;
}

TEST(InducedMoments, BodyTorqueIsMinusTheEnergyGradient) {
  struct Case {
    const char* name;
    Magnetization mz;
  };
  for (const Case& c : {Case{"demag_limited", demag()}, Case{"rigid + SW", rigid_sw(7.5)},
                        Case{"demag_limited + SW", demag(7.5)}, Case{"soft SW", rigid_sw(1.0)}}) {
    for (double b : {0.1, 0.3, 1.0, 3.0}) {
      const Model m = one_sphere(c.mz, b);
      for (double psi : {0.2, 0.7, 1.3}) {
        Vec3 torque;
        energy_at(m, psi, &torque);
        const double h = 1e-5;
        const double de = (energy_at(m, psi + h) - energy_at(m, psi - h)) / (2 * h);
        const double scale = kMs * b;
        EXPECT_NEAR(torque.y(), -de, 1e-6 * scale) << c.name << " B " << b << " psi " << psi;
        EXPECT_NEAR(torque.x(), 0, 1e-12 * scale);
        EXPECT_NEAR(torque.z(), 0, 1e-12 * scale);
      }
    }
  }
}

// Two spheres on the z axis with their easy axes along the field, touching: each moment is
// a (B + B_dip) with a = 3 V / mu0 and B_dip = mu0 m / (2 pi r^3) from the other, so
// m = a B / (1 - d^3 / (4 r^3)) = (4/3) a B at contact (below saturation up to J_s / 4),
// and the pair attracts with 6 (mu0 / 4 pi) m^2 / r^4.
TEST(InducedMoments, TwoSpheresHeadToTailBelowSaturation) {
  for (double gap : {0.0, 0.3}) {
    const double b = 0.1, r = (1 + gap) * kD;
    Spec spec;
    spec.particles.count = 2;
    spec.particles.magnetization = "demag_limited";
    spec.alignment.field_T = b;
    spec.numerics.dipole_every = 1;
    Model m = build_model(spec);
    m.gravity = Vec3::Zero();
    m.side = 100 * kD;
    m.walls = box_walls(m.side);
    m.initial_height = m.final_height = 100 * kD;
    const Vec3 c = Vec3::Constant(50 * kD);
    State s = state_at_rest(m, {c, c + Vec3(0, 0, r)}, {Quat::Identity(), Quat::Identity()});
    Engine e(m, s, true, true);
    StageTimes times;
    ASSERT_EQ(e.compute_forces(1e-12, times), "");
    const double a = 3 * kVolume / kMu0;
    const double want = a * b / (1 - kD * kD * kD / (4 * r * r * r));
    ASSERT_LT(want, kMs);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(e.state().ms[i].z(), want, 1e-9 * want) << "gap " << gap;
      // The field of the moments one pass before the last (within the iteration's tolerance).
      EXPECT_NEAR(e.state().b_dip[i].z(), kMu0 * want / (2 * kPi * r * r * r), 1e-8 * b);
    }
    const double pull = 6e-7 * want * want / (r * r * r * r);
    EXPECT_NEAR(e.state().f_slow[0].z(), pull, 1e-8 * pull);
    EXPECT_NEAR(e.state().f_slow[1].z(), -pull, 1e-8 * pull);
    std::printf("gap %.1f d: m = %.6e A m^2 (%.4f m_s, %.4f of the lone sphere's), pull %.4e N\n", gap, want,
                want / kMs, want / (a * b), pull);
  }
}

// Energy conservation (DESIGN §12): two spheres with induced moments (multidomain with
// anisotropy) fall together from 0.5 d apart in a field at an angle, collide and turn, with
// no dissipation; kinetic + Zeeman and internal + dipolar + elastic energy stays put.
TEST(InducedMoments, EnergyIsConservedWithoutDissipation) {
  for (const char* model : {"demag_limited", "rigid"}) {
    Spec spec;
    spec.particles.count = 2;
    spec.particles.magnetization = model;
    spec.particles.anisotropy_field_T = 2.0;  // soft, so that the moments turn far
    spec.alignment.field_T = 0.2;
    spec.alignment.field_direction = {0.6, 0, 0.8};
    spec.numerics.dipole_every = 1;
    spec.material.gamma_n_per_s_m = 0;
    spec.material.friction = 0;
    Model m = build_model(spec);
    m.gravity = Vec3::Zero();
    m.side = 100 * kD;
    m.walls = box_walls(m.side);
    m.initial_height = m.final_height = 100 * kD;
    const Vec3 c = Vec3::Constant(50 * kD);
    State s = state_at_rest(m, {c, c + Vec3(0.3 * kD, 0.2 * kD, 1.4 * kD)},
                            {Quat(Eigen::AngleAxisd(0.9, Vec3(1, 1, 0).normalized())),
                             Quat(Eigen::AngleAxisd(-0.6, Vec3(0, 1, 1).normalized()))});
    Engine e(m, s, true, true);
    StageTimes times;
    ASSERT_EQ(e.compute_forces(m.dt_alignment, times), "");
    auto total = [&] {
      const Sample o = e.observe(Stage::alignment);
      return o.ke_trans_J + o.ke_rot_J + o.e_zeeman_J + o.e_dipolar_J + o.e_elastic_J;
    };
    const double e0 = total();
    const double scale = kMs * 0.2;
    double worst = 0, ke_max = 0;
    for (int k = 0; k < 40000; ++k) {
      ASSERT_EQ(e.step(m.dt_alignment, times), "");
      worst = std::max(worst, std::abs(total() - e0));
      const Sample o = e.observe(Stage::alignment);
      ke_max = std::max(ke_max, o.ke_trans_J + o.ke_rot_J);
    }
    std::printf("%s: largest energy error %.3e of m_s B, kinetic energy up to %.3e of m_s B\n", model,
                worst / scale, ke_max / scale);
    EXPECT_GT(ke_max, 0.05 * scale) << "the pair hardly moved: a weak test";
    EXPECT_LT(worst, 1e-3 * scale) << model;
  }
}

}  // namespace
}  // namespace magalign
