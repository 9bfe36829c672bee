// The options beyond the paper's model, each against its closed form: the restitution
// dashpot (a measured head-on impact), Stokes drag (the decay of a free sphere's velocity
// and spin), the field's rise, the dipole off switch, and the packed bed's figures.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "engine.hpp"
#include "model.hpp"
#include "observables.hpp"
#include "free_spheres.hpp"

namespace magalign {
namespace {

constexpr double kD = 1e-6;


// Two spheres head on along x at relative speed v (near the box's origin, where a step's
// displacement is resolved finely); the relative speed after they part over v.
double measured_restitution(const Model& m, double v) {
  State s = at_rest(m);
  const double R = m.sphere_radius[0];
  const Vec3 c(1.5 * kD, 50 * kD, 50 * kD);
  s.x[0] = c - Vec3(R + 0.005 * kD, 0, 0);
  s.x[1] = c + Vec3(R + 0.005 * kD, 0, 0);
  s.v[0] = Vec3(0.5 * v, 0, 0), s.v[1] = Vec3(-0.5 * v, 0, 0);
  Engine e(m, s, false, false);
  StageTimes times;
  const double dt = HertzContact::contact_time(m.contact.kn, R / 2, m.body_mass[0] / 2, v) / 400;
  EXPECT_EQ(e.compute_forces(dt, times), "");
  bool touched = false;
  for (long k = 0; k < 1000000; ++k) {
    EXPECT_EQ(e.step(dt, times), "");
    const double gap = (e.state().x[1] - e.state().x[0]).norm() - 2 * R;
    if (gap < 0) touched = true;
    if (touched && gap > 0.001 * kD) return (e.state().v[1] - e.state().v[0]).x() / v;
  }
  ADD_FAILURE() << "the spheres did not part";
  return 0;
}

// material.restitution: the measured restitution of a head-on impact is the one asked for,
// at a slow and a fast impact alike, for particles and for the floor.
TEST(Restitution, HeadOnImpactHasTheRequestedRestitution) {
  for (double e : {0.2, 0.5, 0.9}) {
    Spec spec;
    spec.material.restitution = e;
    const Model m = free_model(2, spec);
    ASSERT_EQ(m.contact.gamma_n, 0);
    ASSERT_GT(m.contact.eta, 0);
    for (double v : {0.5, 4.0}) {
      const double got = measured_restitution(m, v);
      std::printf("restitution %.2f at %.1f m/s: measured %.6f (eta %.6f)\n", e, v, got, m.contact.eta);
      EXPECT_NEAR(got, e, 2e-3) << "e = " << e << ", v = " << v;
    }
  }
}

TEST(Restitution, FloorImpactHasTheRequestedRestitution) {
  Spec spec;
  spec.material.restitution = 0.4;
  const Model m = free_model(1, spec);
  State s = at_rest(m);
  const double R = m.sphere_radius[0], v = 1.0;
  s.x[0] = Vec3(50 * kD, 50 * kD, R + 0.005 * kD);
  s.v[0] = Vec3(0, 0, -v);
  Engine e(m, s, false, false);
  StageTimes times;
  const double dt = HertzContact::contact_time(m.contact.kn, R, m.body_mass[0], v) / 400;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  bool touched = false;
  for (long k = 0; k < 100000; ++k) {
    ASSERT_EQ(e.step(dt, times), "");
    const double z = e.state().x[0].z();
    if (z < R) touched = true;
    if (touched && z > R + 0.001 * kD) break;
  }
  EXPECT_NEAR(e.state().v[0].z() / v, 0.4, 2e-3);
}

// Without the key the contact keeps gamma_n's dashpot: eta 0, gamma_n as Table 1.
TEST(Restitution, UnsetKeepsTheGammaDashpot) {
  const Model m = build_model(Spec{});
  EXPECT_EQ(m.contact.eta, 0);
  EXPECT_EQ(m.contact.gamma_n, 5e7);
  EXPECT_EQ(HertzContact::restitution_eta(1.0), 0);
  EXPECT_GT(HertzContact::restitution_eta(0.3), HertzContact::restitution_eta(0.6));
}

// medium.viscosity_Pa_s: a free sphere's velocity decays as exp(-t / tau_v), tau_v =
// m / (6 pi eta R), and its spin as exp(-t / tau_w), tau_w = I / (8 pi eta R^3).
TEST(StokesDrag, FreeSphereVelocityAndSpinDecayExponentially) {
  Spec spec;
  spec.medium.viscosity_Pa_s = 1e-2;  // a viscous liquid: tau_v ~ 0.04 us
  const Model m = free_model(1, spec);
  const double R = m.sphere_radius[0], mass = m.body_mass[0], eta = m.viscosity;
  const double tau_v = mass / (6 * std::numbers::pi * eta * R);
  const double tau_w = 0.4 * mass * R * R / (8 * std::numbers::pi * eta * R * R * R);
  State s = at_rest(m);
  const Vec3 v0(0.3, -0.2, 0.1), w0(1e6, 2e6, -5e5);
  s.v[0] = v0, s.w[0] = w0;
  Engine e(m, s, false, false);
  StageTimes times;
  const double dt = tau_w / 20000;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  const long steps = std::lround(2 * tau_v / dt);
  for (long k = 1; k <= steps; ++k) {
    ASSERT_EQ(e.step(dt, times), "");
    if (k % (steps / 4) != 0) continue;
    const double t = e.state().time;
    const Vec3 v_want = v0 * std::exp(-t / tau_v), w_want = w0 * std::exp(-t / tau_w);
    EXPECT_NEAR((e.state().v[0] - v_want).norm() / v_want.norm(), 0, 1e-3) << "t = " << t;
    EXPECT_NEAR((e.state().w[0] - w_want).norm() / w_want.norm(), 0, 1e-3) << "t = " << t;
  }
  // A vacuum keeps both.
  const Model vacuum = free_model(1);
  Engine free(vacuum, s, false, false);
  ASSERT_EQ(free.compute_forces(dt, times), "");
  for (int k = 0; k < 100; ++k) ASSERT_EQ(free.step(dt, times), "");
  EXPECT_EQ(free.state().v[0], v0);
  EXPECT_EQ(free.state().w[0], w0);
  // The fast protocol's unloading drag (Engine::set_packing_viscosity) is the same drag.
  Engine unloading(vacuum, s, false, false), medium(m, s, false, false);
  unloading.set_packing_viscosity(eta);
  ASSERT_EQ(unloading.compute_forces(dt, times), "");
  ASSERT_EQ(medium.compute_forces(dt, times), "");
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(unloading.step(dt, times), "");
    ASSERT_EQ(medium.step(dt, times), "");
  }
  EXPECT_EQ(unloading.state().v[0], medium.state().v[0]);
  EXPECT_EQ(unloading.state().w[0], medium.state().w[0]);
  EXPECT_NE(unloading.state().v[0], v0);
}

// alignment.field_ramp_us: the applied field at time t, linear and exponential, and the step.
TEST(FieldRamp, FieldAtFollowsTheRamp) {
  Spec spec;
  spec.alignment.field_T = 1.0;
  Model step = build_model(spec, true);
  EXPECT_EQ(step.field_at(0), step.field);
  spec.alignment.field_ramp_us = 0.2;
  const Model linear = build_model(spec, true);
  spec.alignment.field_ramp = "exponential";
  const Model expo = build_model(spec, true);
  for (double t_us : {0.0, 0.05, 0.1, 0.2, 0.5}) {
    const double t = t_us * 1e-6;
    EXPECT_NEAR(linear.field_at(t).z(), std::min(t_us / 0.2, 1.0), 1e-12) << t_us;
    EXPECT_NEAR(expo.field_at(t).z(), 1 - std::exp(-t_us / 0.2), 1e-12) << t_us;
  }
  // alignment.field_pulse_us: the ramp up to the pulse's end, then no field.
  spec.alignment.field_ramp = "linear";
  spec.alignment.field_pulse_us = 0.3;
  const Model pulse = build_model(spec, true);
  EXPECT_NEAR(pulse.field_at(0.1e-6).z(), 0.5, 1e-12);
  EXPECT_EQ(pulse.field_at(0.299e-6), pulse.field);
  EXPECT_EQ(pulse.field_at(0.3e-6), Vec3::Zero());
  EXPECT_EQ(pulse.field_at(1e-6), Vec3::Zero());
}

// The engine applies the field of the moment: the Zeeman energy -m . B(t) at every step of a
// ramp, and the torque of the ramped field (a sphere at 90 degrees spins up as m B(t)).
TEST(FieldRamp, EngineTorqueAndEnergyFollowTheRamp) {
  Spec spec;
  spec.alignment.field_T = 1.0;
  spec.alignment.field_ramp_us = 0.01;
  Model m = free_model(1, spec);
  State s = at_rest(m);
  s.q[0] = Quat::FromTwoVectors(Vec3::UnitZ(), Vec3::UnitX());  // moment along x, square to B
  Engine e(m, s, true, true);
  StageTimes times;
  const double dt = 1e-11;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  EXPECT_EQ(e.state().stats.e_zeeman, 0);
  double impulse = 0;  // integral of m B(t) dt for the spin
  for (int k = 1; k <= 500; ++k) {
    ASSERT_EQ(e.step(dt, times), "");
    const double t = e.state().time;
    const Vec3 moment = e.state().ms[0];
    EXPECT_NEAR(e.state().stats.e_zeeman, -moment.dot(m.field_at(t)), 1e-12 * m.moment) << k;
    impulse += m.moment * m.field_at(t - 0.5 * dt).z() * dt;
  }
  // The spin about -y (m x B with m along x, B along z): I w = the integral of |m| B(t) dt
  // while the moment has barely turned.
  const double inertia = m.body_inertia[0].x();
  EXPECT_NEAR(-e.state().w[0].y() * inertia / impulse, 1.0, 1e-2);
}

// alignment.dipoles false: two touching head-to-tail spheres in stage 2 feel nothing of each
// other (no list, no force, no energy); with the dipoles they pull together.
TEST(DipolesOff, TouchingPairFeelsNoDipoleForce) {
  for (bool on : {true, false}) {
    Spec spec;
    spec.alignment.dipoles = on;
    Model m = free_model(2, spec);
    m.field = Vec3::Zero();
    State s = at_rest(m);
    s.x[0] = Vec3(50 * kD, 50 * kD, 50 * kD);
    s.x[1] = s.x[0] + Vec3(0, 0, 1.001 * kD);  // nearly touching, head to tail along z
    Engine e(m, s, true, false);
    StageTimes times;
    const double dt = 1e-11;
    ASSERT_EQ(e.compute_forces(dt, times), "");
    for (int k = 0; k < 20; ++k) ASSERT_EQ(e.step(dt, times), "");
    if (on) {
      EXPECT_LT(e.state().stats.e_dipolar, 0);
      EXPECT_GT(e.state().v[0].z(), 0);
    } else {
      EXPECT_EQ(e.state().stats.e_dipolar, 0);
      EXPECT_TRUE(e.state().dipole_neighbours.j.empty());
      EXPECT_TRUE(e.state().f_slow.empty());
      EXPECT_EQ(e.state().v[0], Vec3::Zero());
    }
  }
}

// The packed bed's figures on a simple cubic lattice of 4 x 4 x 6 spheres touching (or not)
// in a 4 d box: every slice pi/6, the bulk pi/6, and 6 neighbours inside, fewer at the
// faces: 2 x 224 / 96 contacts per body.
TEST(PackingProfile, SimpleCubicLattice) {
  for (double spacing : {1.0, 1.02}) {
    Spec spec;
    spec.particles.count = 96;
    spec.container.side_d = 4 * spacing;
    Model m = build_model(spec);
    m.side = 4 * spacing * kD;
    std::vector<Vec3> x;
    for (int k = 0; k < 6; ++k)
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) x.push_back(spacing * kD * Vec3(0.5 + i, 0.5 + j, 0.5 + k));
    State s = state_at_rest(m, x, std::vector<Quat>(96, Quat::Identity()));
    s.lid_z = 6 * spacing * kD;
    const PackingProfile p = packing_profile(m, s);
    EXPECT_NEAR(p.coordination_gap, spacing == 1.0 ? 2.0 * 224 / 96 : 0.0, 1e-12) << spacing;
    if (spacing != 1.0) continue;
    // Six layers, each filling its slice to pi/6; the bulk from 1 d to 4 d holds three.
    ASSERT_EQ(p.slices.size(), 6u);
    for (double v : p.slices) EXPECT_NEAR(v, std::numbers::pi / 6, 1e-12);
    EXPECT_NEAR(p.bulk, std::numbers::pi / 6, 1e-12);
  }
}

}  // namespace
}  // namespace magalign
