// Real powders (docs/model.md, Size distributions and Cohesion): spheres of many sizes, each
// contact with the R_eff and m_eff of its pair, each moment sigma x its mass; the sampled
// sizes against the distribution asked for; van der Waals adhesion against its closed forms;
// and runs with either that do not depend on the thread count or on a resume.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "engine.hpp"
#include "model.hpp"
#include "observables.hpp"
#include "serialize.hpp"
#include "simulation.hpp"
#include "size_distribution.hpp"
#include "free_spheres.hpp"

namespace magalign {
namespace {

constexpr double kD = 1e-6;

Spec two_sizes(double small_d, double large_d) {
  Spec spec;
  spec.particles.count = 2;
  spec.particles.size_distribution.kind = "table";
  spec.particles.size_distribution.table = {{small_d, 1}, {large_d, 1}};
  return spec;
}


TEST(SizeDistribution, MonodisperseIsEqualSpheres) {
  const Model m = build_model(Spec{});
  EXPECT_FALSE(m.sizes_vary);
  EXPECT_TRUE(body_diameters_d(Spec{}.particles, 1000, 1).empty());
  for (int b = 0; b < m.n_bodies; ++b) ASSERT_EQ(m.sphere_radius[b], 0.5 * kD);
}

// Each sphere's mass is rho pi d^3 / 6 of its own d, its moment sigma times that, its
// inertia 2/5 M R^2; the mean body gives the lid height N M / (rho_f side^2).
TEST(SizeDistribution, MassMomentAndInertiaScaleWithTheSize) {
  const Spec spec = two_sizes(0.5, 2.0);
  const Model m = build_model(spec);
  ASSERT_TRUE(m.sizes_vary);
  const double rho = spec.particles.density_g_cm3 * 1e3, sigma = spec.particles.specific_magnetization_Am2_kg;
  double total = 0;
  for (int b = 0; b < 2; ++b) {
    const double r = m.sphere_radius[b];
    const double mass = rho * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    EXPECT_NEAR(m.body_mass[b], mass, 1e-14 * mass);
    EXPECT_NEAR(m.sphere_moment[b], sigma * mass, 1e-14 * sigma * mass);
    EXPECT_NEAR(m.body_inertia[b].x(), 0.4 * mass * r * r, 1e-14 * mass * r * r);
    total += mass;
  }
  std::vector<double> r = m.sphere_radius;
  std::sort(r.begin(), r.end());
  EXPECT_DOUBLE_EQ(r[0], 0.25 * kD);
  EXPECT_DOUBLE_EQ(r[1], 1.0 * kD);
  const double side = spec.container.side_d * kD;
  EXPECT_NEAR(m.final_height, total / (spec.packing.filling_density_g_cm3 * 1e3 * side * side), 1e-12 * m.final_height);
  // The moment ratio of the two is the volume ratio, 4^3.
  const double big = std::max(m.sphere_moment[0], m.sphere_moment[1]);
  const double small = std::min(m.sphere_moment[0], m.sphere_moment[1]);
  EXPECT_NEAR(big / small, 64.0, 1e-12);
  // The auto steps are the smallest sphere's: shorter than for a bed of the large ones.
  Spec large = Spec{};
  large.particles.count = 2;
  large.particles.diameter_um = 2.0;
  const Model ml = build_model(large);
  EXPECT_LT(m.dt_alignment, ml.dt_alignment);
  EXPECT_DOUBLE_EQ(m.contact_radius, 0.25 * kD);
}

// The contact of a small and a large sphere: F = k_n sqrt(R_eff delta) delta with
// R_eff = R_1 R_2 / (R_1 + R_2), and the two spheres feel equal and opposite forces.
TEST(SizeDistribution, TwoSizeContactIsHertzWithTheEffectiveRadius) {
  Spec spec = two_sizes(0.5, 2.0);
  spec.material.gamma_n_per_s_m = 0;
  const Model m = free_model(spec);
  State s = at_rest(m);
  const double r0 = m.sphere_radius[0], r1 = m.sphere_radius[1], delta = 0.004 * kD;
  s.x[1] = s.x[0] + Vec3(r0 + r1 - delta, 0, 0);
  Engine e(m, s, false, false);
  StageTimes times;
  ASSERT_EQ(e.compute_forces(1e-12, times), "");
  const double r_eff = r0 * r1 / (r0 + r1);
  const double hertz = m.contact.kn * std::sqrt(r_eff * delta) * delta;
  EXPECT_NEAR(e.state().f[1].x(), hertz, 1e-9 * hertz);
  EXPECT_NEAR(e.state().f[0].x(), -hertz, 1e-9 * hertz);
  EXPECT_NEAR(e.state().stats.e_elastic, 0.4 * m.contact.kn * std::sqrt(r_eff * delta) * delta * delta,
              1e-9 * hertz * delta);
  // With the median radius for both (the bug this guards against) it would be off by far.
  const double wrong = m.contact.kn * std::sqrt(0.25 * kD * delta) * delta;
  EXPECT_GT(std::abs(wrong - hertz), 0.1 * hertz);
}

// The bed's diameters are the truncated log-normal's quantiles: median d50, and the
// standard deviation of ln d that of the normal cut at the requested quantiles.
TEST(SizeDistribution, LogNormalSampleHasTheRequestedMedianAndSpread) {
  ParticlesSpec p;
  p.size_distribution.kind = "lognormal";
  p.size_distribution.gsd = 1.6;
  p.size_distribution.truncate_quantiles = {0.02, 0.98};
  const int n = 4001;
  std::vector<double> d = body_diameters_d(p, n, 7);
  ASSERT_EQ(static_cast<int>(d.size()), n);
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_NEAR(sorted[n / 2], 1.0, 1e-6);  // the median quantile is 0.5 exactly
  double mean = 0, var = 0;
  for (double x : d) mean += std::log(x) / n;
  for (double x : d) var += (std::log(x) - mean) * (std::log(x) - mean) / n;
  // Variance of a standard normal truncated to [-a, a]: 1 - 2 a phi(a) / (2 Phi(a) - 1).
  const double a = normal_quantile(0.98), phi = std::exp(-0.5 * a * a) / std::sqrt(2 * std::numbers::pi);
  const double truncated = 1 - 2 * a * phi / 0.96;
  EXPECT_NEAR(mean, 0.0, 1e-6);
  EXPECT_NEAR(std::sqrt(var), std::log(1.6) * std::sqrt(truncated), 2e-3 * std::log(1.6));
  EXPECT_NEAR(sorted.front(), std::exp(std::log(1.6) * normal_quantile(0.02 + 0.96 * 0.5 / n)), 1e-9);
  // The seed shuffles the sizes among the bodies, the set stays.
  std::vector<double> other = body_diameters_d(p, n, 8);
  EXPECT_NE(other, d);
  std::sort(other.begin(), other.end());
  EXPECT_EQ(other, sorted);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(normal_quantile(1e-6), -4.753424308822899, 1e-11);
}

// Volume fractions become number fractions through d^3: half the volume in spheres of 0.5 d
// and half in spheres of 1 d is 8 small ones to each large one.
TEST(SizeDistribution, TableOfVolumeFractionsCountsBodies) {
  ParticlesSpec p;
  p.size_distribution.kind = "table";
  p.size_distribution.fractions = "volume";
  p.size_distribution.table = {{0.5, 1}, {1.0, 1}};
  const std::vector<double> d = body_diameters_d(p, 900, 1);
  EXPECT_EQ(std::count(d.begin(), d.end(), 0.5), 800);
  EXPECT_EQ(std::count(d.begin(), d.end(), 1.0), 100);
}

// A short run of a log-normal bed with adhesion and rolling resistance.
Spec polydisperse_run() {
  Spec s;
  s.seed = 3;
  s.particles.count = 60;
  s.particles.size_distribution.kind = "lognormal";
  s.particles.size_distribution.gsd = 1.3;
  s.container.side_d = 5;
  s.container.initial_height_d = 24;
  s.packing.filling_density_g_cm3 = 3.0;
  s.alignment.duration_us = 0.05;
  s.packing.settle_max_us = 1;
  s.numerics.dipole_every = 5;
  s.material.hamaker_J = 1e-19;
  s.material.rolling_friction = 0.1;
  return s;
}

std::string fingerprint(const Simulation& sim) {
  BlobWriter w;
  write_samples(w, sim.series(Stage::packing));
  write_samples(w, sim.series(Stage::alignment));
  Summary s = sim.summary();
  s.time_packing = s.time_alignment = StageTimes{};
  write_summary(w, s);
  write_state(w, sim.engine().state());
  return w.take();
}

// DESIGN §14 with sizes that vary, adhesion and rolling resistance: 1 and 2 threads, and a run stopped in each
// stage and resumed from its checkpoint, give the same bits; the summary has alpha by size.
TEST(SizeDistribution, RunIsTheSameOnAnyThreadCountAndAfterAResume) {
  const Spec spec = polydisperse_run();
  Simulation one(spec, 1);
  const RunResult r = one.run();
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  const std::string ref = fingerprint(one);
  Simulation two(spec, 2);
  ASSERT_EQ(two.run().status, RunStatus::completed);
  EXPECT_TRUE(fingerprint(two) == ref) << "2 threads differ";
  for (Stage stage : {Stage::packing, Stage::alignment}) {
    Simulation first(spec, 1);
    int polls = 0;
    Hooks stop;
    stop.stop_requested = [&] { return first.stage() == stage && ++polls >= 5; };
    ASSERT_EQ(first.run(stop).status, RunStatus::cancelled);
    Simulation resumed = Simulation::resume(spec, first.checkpoint(), 2);
    ASSERT_EQ(resumed.run().status, RunStatus::completed);
    EXPECT_TRUE(fingerprint(resumed) == ref) << "resumed in " << stage_name(stage);
  }
  // A packing reused by another run gives its bed back, sizes and all.
  Simulation again = Simulation::from_packing(spec, one.packing(), 1);
  ASSERT_EQ(again.run().status, RunStatus::completed);
  EXPECT_EQ(again.summary().alpha_final, one.summary().alpha_final);
  const Summary& s = one.summary();
  ASSERT_EQ(s.alpha_by_size_class.size(), 3u);
  EXPECT_LT(s.size_class_diameter_d[0], s.size_class_diameter_d[1]);
  EXPECT_LT(s.size_class_diameter_d[1], s.size_class_diameter_d[2]);
  // Another distribution does not fit the packing.
  Spec other = spec;
  other.particles.size_distribution.gsd = 1.25;
  EXPECT_THROW(Simulation::from_packing(other, one.packing()), std::invalid_argument);
}

// No two spheres overlap at the start, whatever their sizes.
TEST(SizeDistribution, PlacementLeavesNoOverlap) {
  Spec spec = polydisperse_run();
  spec.particles.size_distribution.gsd = 1.8;
  spec.container.side_d = 8;
  spec.container.initial_height_d = 40;
  Simulation sim(spec);
  const Model& m = sim.engine().model();
  const State& s = sim.engine().state();
  for (int i = 0; i < m.n_bodies; ++i)
    for (int j = i + 1; j < m.n_bodies; ++j)
      ASSERT_GT((s.x[i] - s.x[j]).norm(), m.sphere_radius[i] + m.sphere_radius[j]) << i << " " << j;
}

// Cohesion: the pull-off force of a contact is the saturated van der Waals force
// A R_eff / (6 h_0^2) (DMT), whatever the overlap; beyond h_0 it falls as 1/h^2 and ends at
// the cutoff.
TEST(Cohesion, PullOffForceIsTheClosedForm) {
  Spec spec = two_sizes(1.0, 2.0);
  spec.material.gamma_n_per_s_m = 0;
  spec.material.hamaker_J = 1e-19;
  const Model m = free_model(spec);
  const double r0 = m.sphere_radius[0], r1 = m.sphere_radius[1], r_eff = r0 * r1 / (r0 + r1);
  const double h0 = spec.material.vdw_min_separation_nm * 1e-9;
  const double pull_off = 1e-19 * r_eff / (6 * h0 * h0);
  auto force_at = [&](double gap) {
    State s = at_rest(m);
    s.x[1] = s.x[0] + Vec3(r0 + r1 + gap, 0, 0);
    Engine e(m, s, false, false);
    StageTimes times;
    EXPECT_EQ(e.compute_forces(1e-12, times), "");
    return e.state().f[1].x();  // on the sphere at +x: > 0 pushes apart
  };
  // The most tensile force over the approach: at contact, the pull-off force.
  double most = 0;
  for (double gap = -0.002 * kD; gap < 0.01 * kD; gap += 0.00001 * kD) most = std::min(most, force_at(gap));
  std::printf("pull-off %.6g N (closed form %.6g N)\n", -most, pull_off);
  EXPECT_NEAR(-most, pull_off, 1e-3 * pull_off);
  EXPECT_NEAR(force_at(0.0), -pull_off, 1e-9 * pull_off);
  EXPECT_NEAR(force_at(4 * h0), -pull_off / 16, 1e-9 * pull_off);
  EXPECT_EQ(force_at(m.vdw.cutoff * 1.01), 0.0);
  EXPECT_EQ(m.vdw.cutoff, spec.material.vdw_cutoff_d * kD);
}

// Head on at speed v: the energy (kinetic + Hertz + van der Waals) of an undamped collision
// is kept, and with a dashpot of restitution e the pair sticks when it arrives too slowly to
// pay for the work of adhesion on the way out, and parts when fast.
struct Collision {
  bool stuck;
  double energy_drift;  // undamped: max |E - E_0| / (m_eff v^2 / 2)
};
Collision collide(const Spec& spec, double v) {
  const Model m = free_model(spec);
  State s = at_rest(m);
  const double r0 = m.sphere_radius[0], r1 = m.sphere_radius[1];
  const Vec3 c(10 * kD, 50 * kD, 50 * kD);
  const double start = 0.5 * m.vdw.cutoff + 0.5 * (r0 + r1);
  s.x[0] = c - Vec3(start * m.body_mass[1] / (m.body_mass[0] + m.body_mass[1]), 0, 0);
  s.x[1] = s.x[0] + Vec3(r0 + r1 + m.vdw.cutoff * 1.2, 0, 0);
  const double m0 = m.body_mass[0], m1 = m.body_mass[1], m_eff = m0 * m1 / (m0 + m1);
  s.v[0] = Vec3(v * m1 / (m0 + m1), 0, 0), s.v[1] = Vec3(-v * m0 / (m0 + m1), 0, 0);
  Engine e(m, s, false, false);
  StageTimes times;
  const double dt = HertzContact::contact_time(m.contact.kn, r0 * r1 / (r0 + r1), m_eff, v) / 400;
  EXPECT_EQ(e.compute_forces(dt, times), "");
  auto energy = [&] {
    const Sample o = e.observe(Stage::packing);
    return o.ke_trans_J + o.e_elastic_J;
  };
  const double e0 = energy(), scale = 0.5 * m_eff * v * v;
  Collision out{false, 0};
  bool touched = false;
  for (long k = 0; k < 400000; ++k) {
    EXPECT_EQ(e.step(dt, times), "");
    out.energy_drift = std::max(out.energy_drift, std::abs(energy() - e0) / scale);
    const double gap = (e.state().x[1] - e.state().x[0]).norm() - r0 - r1;
    if (gap < 0) touched = true;
    if (touched && gap > m.vdw.cutoff) return out;
  }
  out.stuck = true;
  return out;
}

TEST(Cohesion, AdhesiveCollisionKeepsItsEnergyOrSticks) {
  Spec spec = two_sizes(1.0, 1.0);
  spec.material.hamaker_J = 1e-19;
  spec.material.gamma_n_per_s_m = 0;
  const Collision elastic = collide(spec, 0.5);
  EXPECT_FALSE(elastic.stuck);
  EXPECT_LT(elastic.energy_drift, 1e-3);
  // The work to part from contact: the well depth A R_eff / 6 (1/h_0 - 1/h_c); the pair
  // leaves a restitution-e impact with (e v)^2 m_eff / 2 of its arrival's energy and the
  // well's (entered on the way in, paid back on the way out) roughly cancels: it sticks
  // when e^2 (m_eff v^2 / 2 + W) < W.
  spec.material.restitution = 0.5;
  const Model m = build_model(spec);
  const double r = m.sphere_radius[0], r_eff = r / 2, m_eff = m.body_mass[0] / 2;
  const double h0 = m.vdw.min_separation, hc = m.vdw.cutoff;
  const double well = 1e-19 * r_eff / 6 * (1 / h0 - 1 / hc);
  const double e2 = 0.25, v_c = std::sqrt(2 * well * (1 - e2) / e2 / m_eff);
  std::printf("critical speed about %.4g m/s\n", v_c);
  EXPECT_TRUE(collide(spec, 0.3 * v_c).stuck);
  EXPECT_FALSE(collide(spec, 3 * v_c).stuck);
}

// Rolling resistance on the floor: one sphere resting under a raised gravity (so that it
// stops within a few 1e5 steps), at its Hertz overlap, far from the side walls.
struct OnFloor {
  Model m;
  State s;
  double dt;
};
OnFloor on_floor(double mu_r) {
  Spec spec;
  spec.particles.count = 1;
  spec.material.rolling_friction = mu_r;
  OnFloor f{free_model(spec), {}, 0};
  f.m.gravity = Vec3(0, 0, -1e4);
  f.s = at_rest(f.m);
  const double R = f.m.sphere_radius[0], mass = f.m.body_mass[0];
  const auto rest = HertzContact::at_rest(f.m.wall_contact.kn, R, mass * 1e4);
  f.s.x[0] = Vec3(20 * kD, 50 * kD, R - rest.overlap);
  f.dt = std::numbers::pi * std::sqrt(mass / rest.stiffness) / 50;
  return f;
}

// A sphere rolling without slip at v_0 on the floor feels the torque mu_r R F_n of the
// slider; (m + I / R^2) dv/dt = -mu_r F_n gives the deceleration mu_r g / 1.4 and the
// distance 0.7 v_0^2 / (mu_r g). Without rolling resistance it rolls on.
TEST(RollingResistance, SphereRollingOnTheFloorStopsAtThePredictedDistance) {
  const double v0 = 0.01, g = 1e4;
  for (double mu_r : {0.1, 0.0}) {
    OnFloor f = on_floor(mu_r);
    const double R = f.m.sphere_radius[0];
    f.s.v[0] = Vec3(v0, 0, 0), f.s.w[0] = Vec3(0, v0 / R, 0);
    const double x0 = f.s.x[0].x();
    Engine e(f.m, f.s, false, false);
    StageTimes times;
    ASSERT_EQ(e.compute_forces(f.dt, times), "");
    const double predicted = mu_r > 0 ? 0.7 * v0 * v0 / (mu_r * g) : 0;
    const double t_stop = 1.4 * v0 / (0.1 * g);
    double travelled = -1;
    for (long k = 0; k * f.dt < 1.2 * t_stop; ++k) {
      ASSERT_EQ(e.step(f.dt, times), "");
      if (e.state().v[0].x() <= 0) {
        travelled = e.state().x[0].x() - x0;
        break;
      }
    }
    if (mu_r > 0) {
      std::printf("rolled %.5g m, predicted %.5g m\n", travelled, predicted);
      EXPECT_NEAR(travelled, predicted, 0.02 * predicted);
      // It stays: the spring holds it (the slider no longer slips).
      for (int k = 0; k < 2000; ++k) ASSERT_EQ(e.step(f.dt, times), "");
      EXPECT_LT(std::abs(e.state().x[0].x() - x0 - travelled), 1e-3 * predicted);
    } else {
      EXPECT_LT(travelled, 0);  // never stopped
      EXPECT_GT(e.state().v[0].x(), 0.99 * v0);
    }
  }
}

// A torque on the sphere (the field's on its moment, about y) below the limit mu_r R F_n is
// held by the rolling spring: the sphere does not turn; above it, it rolls away.
TEST(RollingResistance, TorqueBelowTheLimitIsResisted) {
  const double mu_r = 0.1, g = 1e4;
  for (double share : {0.5, 2.0}) {
    OnFloor f = on_floor(mu_r);
    const double R = f.m.sphere_radius[0], mass = f.m.body_mass[0];
    const double limit = mu_r * R * mass * g;
    f.m.field = Vec3(share * limit / f.m.sphere_moment[0], 0, 0);  // m x B along +y, |m| B = share x limit
    Engine e(f.m, f.s, false, true);
    StageTimes times;
    ASSERT_EQ(e.compute_forces(f.dt, times), "");
    for (int k = 0; k < 100000; ++k) ASSERT_EQ(e.step(f.dt, times), "");
    const double turned = std::asin(std::min(1.0, std::abs((e.state().q[0] * Vec3::UnitZ()).x())));
    std::printf("torque %.1f x the limit: turned %.3g rad\n", share, turned);
    if (share < 1) EXPECT_LT(turned, 1e-4);
    else EXPECT_GT(turned, 1e-2);
  }
}

}  // namespace
}  // namespace magalign
