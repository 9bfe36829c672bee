// How a spec's settings reach the physics: the model built from a spec with no default
// value left against hand formulas written from SPEC §1-§5 and docs/model.md, then one
// short run per group of keys that shows the engine uses them (a pendulum about a tilted
// field, sliding on a wall, a tangential oscillation, a free fall, the dipole cutoff).
#include "model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "engine.hpp"

namespace magalign {
namespace {

constexpr double kPi = std::numbers::pi;

// Every key that feeds the model set away from its default.
Spec odd_spec() {
  Spec s;
  s.seed = 99;
  s.particles.count = 7;
  s.particles.diameter_um = 2.5;
  s.particles.density_g_cm3 = 6.1;
  s.particles.specific_magnetization_Am2_kg = 120.0;
  s.material.youngs_modulus_GPa = 170.0;
  s.material.kn_over_E = 0.61;
  s.material.kt_over_kn = 0.45;
  s.material.gamma_n_per_s_m = 3.3e7;
  s.material.gammat_over_gamman = 0.37;
  s.material.friction = 0.42;
  s.material.wall_friction = 0.17;
  s.container.side_d = 12.0;
  s.container.initial_height_d = 150.0;
  s.packing.filling_density_g_cm3 = 2.9;
  s.packing.gravity_m_s2 = 7.3;
  s.packing.lid_speed_m_s = 4.1;
  s.packing.lid_slow_speed_m_s = 0.35;
  s.packing.slow_zone_d = 3.5;
  s.packing.settle_rms_speed_m_s = 2e-4;
  s.packing.settle_max_us = 1234.0;
  s.packing.impact_steps = 13.0;
  s.alignment.field_T = 0.73;
  s.alignment.field_direction = {1.0, 2.0, 2.0};  // |.| = 3: the model normalises
  s.alignment.duration_us = 2.2;
  s.alignment.plateau = {true, 0.3, 2e-3};
  s.alignment.dipole_cutoff_d = 3.1;
  s.numerics.skin_d = 0.15;
  s.numerics.contact_steps = 60.0;
  s.numerics.max_overlap_d = 0.07;
  s.output.sample_every_us = 0.02;
  s.output.packing_sample_every_us = 0.7;
  s.output.histogram_bins = 17;
  return s;
}

void expect_rel(double got, double want, double tol, const char* what) {
  EXPECT_NEAR(got / want, 1.0, tol) << what << ": got " << got << ", expected " << want;
}

TEST(ModelFromSpec, ParticleConstantsFollowTheSpec) {
  const Spec s = odd_spec();
  const Model m = build_model(s);
  const double d = 2.5e-6, R = d / 2, rho = 6100.0;
  const double mass = rho * kPi / 6 * d * d * d;
  ASSERT_EQ(m.n_bodies, 7);
  ASSERT_EQ(m.n_spheres, 7);
  expect_rel(m.diameter, d, 1e-15, "diameter");
  for (int i = 0; i < m.n_bodies; ++i) {
    expect_rel(m.sphere_radius[i], R, 1e-15, "radius");
    expect_rel(m.body_mass[i], mass, 1e-14, "mass = rho pi d^3 / 6");
    expect_rel(m.sphere_moment[i], 120.0 * mass, 1e-14, "|m| = sigma mass (SPEC §1)");
    expect_rel(m.body_inertia[i].x(), 0.4 * mass * R * R, 1e-14, "I = 2/5 m R^2");
    expect_rel(m.body_volume[i], kPi / 6 * d * d * d, 1e-14, "volume");
  }
  EXPECT_EQ(m.seed, 99u);
}

TEST(ModelFromSpec, MomentOfTheTableOneSphere) {
  // SPEC §1: 1 um, 7.5 g/cm3, sigma = 148.6 A m^2/kg give "about 5.84e-13 A m^2".
  EXPECT_NEAR(build_model(Spec{}).sphere_moment[0], 5.84e-13, 0.01e-13);
}

TEST(ModelFromSpec, ContactConstantsFollowTheSpec) {
  const Model m = build_model(odd_spec());
  const double kn = 0.61 * 170e9;
  expect_rel(m.contact.kn, kn, 1e-15, "k_n = kn_over_E E");
  expect_rel(m.contact.kt, 0.45 * kn, 1e-15, "k_t = kt_over_kn k_n");
  expect_rel(m.contact.gamma_n, 3.3e7, 1e-15, "gamma_n");
  expect_rel(m.contact.gamma_t, 0.37 * 3.3e7, 1e-15, "gamma_t = gammat_over_gamman gamma_n");
  EXPECT_EQ(m.contact.mu, 0.42);
  // The wall contact is the particles' law with the wall's friction.
  EXPECT_EQ(m.wall_contact.kn, m.contact.kn);
  EXPECT_EQ(m.wall_contact.kt, m.contact.kt);
  EXPECT_EQ(m.wall_contact.gamma_n, m.contact.gamma_n);
  EXPECT_EQ(m.wall_contact.gamma_t, m.contact.gamma_t);
  EXPECT_EQ(m.wall_contact.mu, 0.17);
  Spec same = odd_spec();
  same.material.wall_friction.reset();
  EXPECT_EQ(build_model(same).wall_contact.mu, 0.42) << "unset wall_friction is the particles' friction";
}

TEST(ModelFromSpec, ContainerPackingAndAlignmentFollowTheSpec) {
  const Model m = build_model(odd_spec());
  const double d = 2.5e-6;
  const double mass = 6100.0 * kPi / 6 * d * d * d;
  EXPECT_EQ(m.gravity, Vec3(0, 0, -7.3));
  expect_rel(m.side, 12 * d, 1e-15, "side");
  expect_rel(m.initial_height, 150 * d, 1e-15, "initial height");
  expect_rel(m.final_height, 7 * mass / (2900.0 * 144 * d * d), 1e-14, "h = N m / (rho_f side^2)");
  EXPECT_EQ(m.lid_speed, 4.1);
  EXPECT_EQ(m.lid_slow_speed, 0.35);
  expect_rel(m.slow_zone, 3.5 * d, 1e-15, "slow zone");
  EXPECT_EQ(m.settle_rms_speed, 2e-4);
  expect_rel(m.settle_max_time, 1234e-6, 1e-15, "settle_max");
  EXPECT_EQ(m.packing_impact_steps, 13.0);
  expect_rel(m.packing_sample_every, 0.7e-6, 1e-15, "packing sample interval");
  const Vec3 field = 0.73 / 3.0 * Vec3(1, 2, 2);
  EXPECT_LE((m.field - field).norm(), 1e-15) << "field " << m.field.transpose();
  ASSERT_TRUE(m.dipole_cutoff.has_value());
  expect_rel(*m.dipole_cutoff, 3.1 * d, 1e-15, "dipole cutoff");
  expect_rel(m.duration, 2.2e-6, 1e-15, "duration");
  EXPECT_TRUE(m.plateau.enabled);
  EXPECT_EQ(m.plateau.window_us, 0.3);
  EXPECT_EQ(m.plateau.tolerance, 2e-3);
  expect_rel(m.sample_every, 0.02e-6, 1e-15, "sample interval");
  expect_rel(m.skin, 0.15 * d, 1e-15, "skin");
  expect_rel(m.max_overlap, 0.07 * d, 1e-15, "max overlap");
  EXPECT_EQ(m.histogram_bins, 17);
  Spec all_pairs = odd_spec();
  all_pairs.alignment.dipole_cutoff_d.reset();
  EXPECT_FALSE(build_model(all_pairs).dipole_cutoff.has_value());
}

// The box as walls: inward normals, positions, the lid the one that moves; in the order of
// State::wall_history (x = 0, x = side, y = 0, y = side, floor, lid).
TEST(ModelFromSpec, WallsAreTheBoxInTheirStoredOrder) {
  const Model m = build_model(odd_spec());
  ASSERT_EQ(m.walls.size(), 6u);
  const Vec3 normals[6] = {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1)};
  const double positions[6] = {0, m.side, 0, m.side, 0, 0};
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(m.walls[k].normal(), normals[k]) << "wall " << k;
    EXPECT_EQ(m.walls[k].position, positions[k]) << "wall " << k;
    EXPECT_EQ(m.walls[k].lid, k == 5) << "wall " << k;
  }
}

// The lid's schedule (docs/model.md, Stage 1) and the longest stage 1 it implies.
TEST(ModelFromSpec, LidScheduleAndPackingTimeEstimate) {
  const Model m = build_model(odd_spec());
  const double d = 2.5e-6, h = m.final_height;
  EXPECT_EQ(m.lid_schedule(150 * d), 4.1);
  EXPECT_EQ(m.lid_schedule(h + 3.6 * d), 4.1);
  EXPECT_EQ(m.lid_schedule(h + 3.4 * d), 0.35);
  EXPECT_EQ(m.lid_schedule(h), 0.0);
  EXPECT_EQ(m.lid_schedule(h - d), 0.0);
  const double estimate = (150 * d - h - 3.5 * d) / 4.1 + 3.5 * d / 0.35 + 1234e-6;
  expect_rel(m.packing_time_estimate, estimate, 1e-12, "stage 1 estimate");
  EXPECT_EQ(m.packing_progress_time, m.packing_time_estimate) << "the paper's protocol: progress counts on it";
  // The fast protocol's progress counts on its settling under the heavier gravity, shorter
  // by sqrt(scale), and the unloading; the bound on its cost stays the estimate.
  Spec fast = odd_spec();
  fast.packing.protocol = "fast";
  const Model f = build_model(fast);
  expect_rel(f.packing_time_estimate, estimate, 1e-12, "stage 1 estimate, fast");
  expect_rel(f.packing_progress_time, estimate - 1234e-6 + 1234e-6 / 100 + fast.packing.unload_us * 1e-6, 1e-12, "stage 1 progress time, fast");
}

// A model built for its figures alone has every constant of the full one and no arrays.
TEST(ModelFromSpec, FiguresOnlyModelHasTheSameConstants) {
  for (const char* shape : {"sphere", "rod"}) {
    Spec s = odd_spec();
    s.particles.shape = shape;
    const Model full = build_model(s), figures = build_model(s, true);
    EXPECT_TRUE(figures.sphere_radius.empty() && figures.body_mass.empty()) << shape;
    EXPECT_EQ(figures.n_spheres, full.n_spheres) << shape;
    for (auto [a, b] : {std::pair{figures.mass, full.body_mass[0]}, {figures.volume, full.body_volume[0]},
                        {figures.final_height, full.final_height}, {figures.dt_packing, full.dt_packing},
                        {figures.dt_alignment, full.dt_alignment}, {figures.packing_time_estimate, full.packing_time_estimate},
                        {figures.normal_damping_ratio, full.normal_damping_ratio}, {figures.contact_mass, full.contact_mass}})
      EXPECT_EQ(a, b) << shape;
    double moment = 0;
    for (int k = 0; k < full.spheres_per_body; ++k) moment += full.sphere_moment[k];
    expect_rel(figures.moment, moment, 1e-14, "moment sigma M = sum of the sphere moments");
  }
}

// zeta = c / (2 sqrt(k m_eff)) at the overlap under the larger of a head-to-tail dipole pull
// and the weight, written out (SPEC §4 note).
TEST(ModelFromSpec, NormalDampingRatioOfTheRestingContact) {
  const Model m = build_model(odd_spec());
  const double d = 2.5e-6, R = d / 2, kn = 0.61 * 170e9;
  const double mass = 6100.0 * kPi / 6 * d * d * d, moment = 120.0 * mass;
  const double pull = std::max(6e-7 * moment * moment / std::pow(d, 4), mass * 7.3);
  const double delta = std::pow(pull / (kn * std::sqrt(R / 2)), 2.0 / 3.0);
  const double k = 1.5 * kn * std::sqrt(R / 2 * delta), c = mass / 2 * 3.3e7 * std::sqrt(R / 2 * delta);
  expect_rel(m.normal_damping_ratio, c / (2 * std::sqrt(k * mass / 2)), 1e-12, "damping ratio");
}

// Stage 1's contacts: the paper's protocol keeps the material's; the fast one has gamma
// dashpots that give the resting contact of the dt rule under 1 g (the column's weight) the
// damping ratio asked for, with the material's gamma_t / gamma_n.
TEST(ModelFromSpec, PackingContactsOfTheProtocols) {
  Spec s = odd_spec();
  s.packing.protocol = "paper";
  const Model paper = build_model(s);
  EXPECT_EQ(paper.packing_gravity_scale, 1);
  EXPECT_EQ(paper.unload_time, 0);
  EXPECT_EQ(paper.packing_contact.gamma_n, paper.contact.gamma_n);
  EXPECT_EQ(paper.packing_wall_contact.mu, paper.wall_contact.mu);

  s.packing.protocol = "fast";
  s.packing.gravity_scale = 250;
  s.packing.damping_ratio = 0.45;
  s.packing.unload_us = 3.5;
  const Model m = build_model(s);
  EXPECT_EQ(m.packing_gravity_scale, 250);
  EXPECT_DOUBLE_EQ(m.unload_time, 3.5e-6);
  const double d = 2.5e-6, R = d / 2, kn = 0.61 * 170e9;
  const double mass = 6100.0 * kPi / 6 * d * d * d;
  const double h_over_d = 7 * mass / (2900.0 * 144 * d * d) / d;
  const double weight = std::max(1.0, h_over_d) * mass * 7.3;  // at 1 g
  const double delta = std::pow(weight / (kn * std::sqrt(R / 2)), 2.0 / 3.0);
  const double k = 1.5 * kn * std::sqrt(R / 2 * delta);
  for (const HertzContact::Params* c : {&m.packing_contact, &m.packing_wall_contact}) {
    const double damping = mass / 2 * c->gamma_n * std::sqrt(R / 2 * delta);
    expect_rel(damping / (2 * std::sqrt(k * mass / 2)), 0.45, 1e-12, "packing damping ratio");
    expect_rel(c->gamma_t, 0.37 * c->gamma_n, 1e-12, "packing gamma_t");
    EXPECT_EQ(c->eta, 0);
    EXPECT_EQ(c->kn, m.contact.kn);
  }
  EXPECT_EQ(m.packing_contact.mu, 0.42);
  EXPECT_EQ(m.packing_wall_contact.mu, 0.17);
  EXPECT_EQ(m.contact.gamma_n, 3.3e7) << "stage 2 keeps the material's damping";
}

// The auto steps from docs/model.md ("Time steps"), written out with the spec's numbers.
TEST(ModelFromSpec, AutoTimeStepsFollowTheirRules) {
  const Spec s = odd_spec();
  const Model m = build_model(s);
  const double d = 2.5e-6, R = d / 2, kn = 0.61 * 170e9, steps = 60;
  const double mass = 6100.0 * kPi / 6 * d * d * d, moment = 120.0 * mass;
  auto tau = [&](double r_eff, double m_eff, double v) {  // SPEC §5
    return 3.218 * std::pow(m_eff * m_eff / (kn * kn * r_eff * v), 0.2);
  };
  // Stage 2: a pair turning |m| B plus a head-to-tail contact's 2 mu0 m^2 / (4 pi d^3) into
  // relative motion; the field's rotation period resolved by 100 steps.
  const double e_mag = moment * 0.73 + 2e-7 * moment * moment / (d * d * d);
  const double v = std::sqrt(2 * e_mag / (mass / 2));
  const double t_pair = tau(R / 2, mass / 2, v), t_wall = tau(R, mass, v);
  const double dt_rot = 2 * kPi / std::sqrt(e_mag / (0.4 * mass * R * R)) / 100;
  expect_rel(m.contact_time_alignment, std::min(t_pair, t_wall), 1e-12, "stage 2 contact time");
  expect_rel(m.dt_alignment, std::min(std::min(t_pair, t_wall) / steps, dt_rot), 1e-12, "stage 2 dt");
  // Stage 1: the bottom contact under the weight of the column (final height / d spheres)
  // oscillates at the linearised Hertz stiffness 1.5 k_n sqrt(R_eff delta); half a period
  // lasts contact_steps steps.
  // The fast protocol takes that weight under its settling gravity.
  const double h_over_d = 7 * mass / (2900.0 * 144 * d * d) / d;
  auto resting_dt = [&](double g) {
    const double weight = std::max(1.0, h_over_d) * mass * g;
    const double delta = std::pow(weight / (kn * std::sqrt(R / 2)), 2.0 / 3.0);
    const double k_lin = 1.5 * kn * std::sqrt(R / 2 * delta);
    return kPi * std::sqrt(mass / 2 / k_lin) / steps;
  };
  ASSERT_EQ(s.packing.protocol, "paper");
  expect_rel(m.dt_packing, resting_dt(7.3), 1e-12, "stage 1 dt, the paper's protocol");
  EXPECT_FALSE(m.dt_packing_fixed);
  Spec fast = s;
  fast.packing.protocol = "fast";
  expect_rel(build_model(fast).dt_packing, resting_dt(7.3 * fast.packing.gravity_scale), 1e-12,
             "stage 1 dt, the fast protocol");
  // Without gravity the impact rule at twice the slow lid speed stands in.
  Spec weightless = s;
  weightless.packing.gravity_m_s2 = 0;
  expect_rel(build_model(weightless).dt_packing, std::min(tau(R / 2, mass / 2, 0.7), tau(R, mass, 0.7)) / 13,
             1e-12, "stage 1 dt without gravity");
  // Set steps win over the rules.
  Spec fixed = s;
  fixed.packing.dt_s = 3e-10;
  fixed.alignment.dt_s = 4e-12;
  const Model mf = build_model(fixed);
  EXPECT_EQ(mf.dt_packing, 3e-10);
  EXPECT_TRUE(mf.dt_packing_fixed);
  EXPECT_EQ(mf.dt_alignment, 4e-12);
}

// One sphere in a box so large that no wall is near, built from the spec as a user sets it.
Spec one_sphere_spec() {
  Spec s;
  s.particles.count = 1;
  s.container.side_d = 100;
  s.container.initial_height_d = 100;
  return s;
}

State one_sphere_at(const Model& m, const Vec3& x, const Quat& q = Quat::Identity()) {
  return state_at_rest(m, {x}, {q});
}

// A sphere whose moment starts 2 degrees off a tilted field swings about the field's
// direction with omega = sqrt(|m| B / I) (SPEC §4), |m| and I from the spec.
TEST(ModelBehaviour, SphereSwingsAboutATiltedFieldAtItsPeriod) {
  Spec s = one_sphere_spec();
  s.packing.gravity_m_s2 = 0;
  s.alignment.field_T = 0.37;
  s.alignment.field_direction = {1.0, 0.0, 1.0};
  s.particles.specific_magnetization_Am2_kg = 90.0;
  const Model m = build_model(s);
  const double d = 1e-6, mass = 7500.0 * kPi / 6 * d * d * d;
  const double omega = std::sqrt(90.0 * mass * 0.37 / (0.4 * mass * 0.25 * d * d));
  const double period = 2 * kPi / omega;

  const Vec3 b = Vec3(1, 0, 1).normalized(), e = Vec3(1, 0, -1).normalized();
  const double theta0 = 2.0 * kPi / 180;
  const Vec3 start = std::cos(theta0) * b + std::sin(theta0) * e;
  Engine eng(m, one_sphere_at(m, Vec3::Constant(50 * d), Quat::FromTwoVectors(Vec3::UnitZ(), start)), false, true);
  const double dt = period / 2000;
  StageTimes times;
  ASSERT_EQ(eng.compute_forces(dt, times), "");
  auto angle = [&] {  // signed angle from the field in the plane of b and e
    const Vec3 a = eng.state().q[0] * m.easy_axis_body;
    return std::atan2(a.dot(e), a.dot(b));
  };
  std::vector<double> crossings;
  double prev = angle(), amplitude = 0;
  for (long k = 0; k < std::lround(3.3 * period / dt); ++k) {
    ASSERT_EQ(eng.step(dt, times), "");
    const double a = angle(), t = eng.state().time;
    amplitude = std::max(amplitude, std::abs(a));
    if ((prev > 0) != (a > 0)) crossings.push_back(t - dt + dt * prev / (prev - a));
    prev = a;
  }
  ASSERT_GE(crossings.size(), 6u) << "the moment does not swing about the field's direction";
  const double measured = 2 * (crossings.back() - crossings.front()) / (crossings.size() - 1);
  EXPECT_NEAR(measured / period, 1.0, 0.005);
  EXPECT_NEAR(amplitude, theta0, 1e-3 * theta0) << "swings about another direction";
  EXPECT_NEAR(crossings.front() / period, 0.25, 0.005);
  // alpha is measured along the field: 2 degrees off it at the start.
  EXPECT_NEAR(Engine(m, one_sphere_at(m, Vec3::Constant(50 * d), Quat::FromTwoVectors(Vec3::UnitZ(), start)),
                     false, true).observe(Stage::alignment).alpha,
              std::cos(theta0), 1e-12);
}

// A sphere resting on the floor under gravity g, pushed along x without spin, slides with
// the deceleration mu_wall g until it rolls (at 5/7 of its speed).
TEST(ModelBehaviour, SlidingOnTheFloorObeysTheWallFriction) {
  Spec s = one_sphere_spec();
  s.packing.gravity_m_s2 = 1e6;  // a firm contact in a few thousand steps
  s.material.friction = 0.9;
  s.material.wall_friction = 0.2;
  const Model m = build_model(s);
  const double d = 1e-6, R = d / 2, mass = 7500.0 * kPi / 6 * d * d * d, kn = 0.733 * 150e9;
  const double delta = std::pow(mass * 1e6 / (kn * std::sqrt(R)), 2.0 / 3.0);  // resting overlap
  State st = one_sphere_at(m, Vec3(50 * d, 50 * d, R - delta));
  const double v0 = 0.2;
  st.v[0] = Vec3(v0, 0, 0);
  Engine eng(m, st, false, false);
  const double dt = 1e-11;
  StageTimes times;
  ASSERT_EQ(eng.compute_forces(dt, times), "");
  auto run_to = [&](double t) {
    while (eng.state().time < t - 0.5 * dt) ASSERT_EQ(eng.step(dt, times), "");
  };
  const double t1 = 0.5e-7, t2 = 2.0e-7;  // rolling starts at 2 v0 / (7 mu g) = 2.9e-7 s
  run_to(t1);
  const double v1 = eng.state().v[0].x();
  run_to(t2);
  const double v2 = eng.state().v[0].x();
  const double decel = (v1 - v2) / (t2 - t1);
  EXPECT_NEAR(decel / (0.2 * 1e6), 1.0, 0.01) << "deceleration " << decel << " m/s^2";
  EXPECT_NEAR(eng.state().x[0].z(), R - delta, 0.05 * delta) << "the sphere left its resting overlap";
}

// A sphere resting on the floor with friction too high to slip, nudged along x: the
// contact point oscillates on the tangential spring k_t sqrt(R delta) against the mass
// m_t = 1 / (1/m + l^2/I) (l = R - delta/2, I = 2/5 m R^2), damped by m gamma_t sqrt(R delta):
// m_t s'' = -k_t sqrt(R delta) s - m gamma_t sqrt(R delta) s'.
TEST(ModelBehaviour, TangentialSpringAndDashpotFollowTheirRatios) {
  Spec s = one_sphere_spec();
  s.packing.gravity_m_s2 = 1e6;
  s.material.friction = 10;
  s.material.kt_over_kn = 0.5;
  s.material.gamma_n_per_s_m = 1e16;  // ~2e8 x Table 1, so the decay shows within a few periods
  s.material.gammat_over_gamman = 0.4;
  const Model m = build_model(s);
  const double d = 1e-6, R = d / 2, mass = 7500.0 * kPi / 6 * d * d * d, kn = 0.733 * 150e9;
  const double delta = std::pow(mass * 1e6 / (kn * std::sqrt(R)), 2.0 / 3.0);
  const double hertz = std::sqrt(R * delta), lever = R - 0.5 * delta;
  const double m_t = 1.0 / (1.0 / mass + lever * lever / (0.4 * mass * R * R));
  const double kt = 0.5 * kn, gamma_t = 0.4 * 1e16;
  const double w0 = std::sqrt(kt * hertz / m_t), beta = mass * gamma_t * hertz / (2 * m_t);
  const double wd = std::sqrt(w0 * w0 - beta * beta);
  ASSERT_GT(beta / w0, 0.02);

  State st = one_sphere_at(m, Vec3(50 * d, 50 * d, R - delta));
  st.v[0] = Vec3(1e-4, 0, 0);
  Engine eng(m, st, false, false);
  const double dt = 2 * kPi / wd / 2000;
  StageTimes times;
  ASSERT_EQ(eng.compute_forces(dt, times), "");
  auto spring = [&] { return eng.state().wall_history[4].x(); };  // sphere 0, floor
  std::vector<double> crossings, peaks;
  double prev = spring(), prev2 = prev;
  for (long k = 0; k < 5 * 2000; ++k) {
    ASSERT_EQ(eng.step(dt, times), "");
    const double x = spring(), t = eng.state().time;
    if (prev < 0 && x >= 0) crossings.push_back(t - dt + dt * prev / (prev - x));
    if (prev > prev2 && prev > x) peaks.push_back(prev);
    prev2 = prev, prev = x;
  }
  ASSERT_GE(crossings.size(), 4u);
  ASSERT_GE(peaks.size(), 4u);
  const double period = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  const double decay = std::log(peaks.front() / peaks.back()) / (period * (peaks.size() - 1));
  EXPECT_NEAR(period * wd / (2 * kPi), 1.0, 0.005) << "period " << period << " s";
  EXPECT_NEAR(decay / beta, 1.0, 0.02) << "decay rate " << decay << " 1/s";
  EXPECT_EQ(eng.state().stats.contacts, 0);  // a wall contact, not a pair
}

// A sphere dropped in free space falls at the spec's gravity: velocity Verlet is exact for
// a constant force.
TEST(ModelBehaviour, DroppedSphereAcceleratesAtTheSetGravity) {
  Spec s = one_sphere_spec();
  s.packing.gravity_m_s2 = 3.7;
  const Model m = build_model(s);
  const double d = 1e-6;
  const Vec3 x0 = Vec3::Constant(50 * d);
  Engine eng(m, one_sphere_at(m, x0), false, false);
  const double dt = 1e-9;
  StageTimes times;
  ASSERT_EQ(eng.compute_forces(dt, times), "");
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(eng.step(dt, times), "");
  const double t = eng.state().time;
  EXPECT_NEAR(eng.state().v[0].z() / (-3.7 * t), 1.0, 1e-9);
  EXPECT_NEAR((eng.state().x[0].z() - x0.z()) / (-0.5 * 3.7 * t * t), 1.0, 1e-6);
  EXPECT_EQ(eng.state().v[0].x(), 0.0);
}

// Two parallel moments side by side at 2.8 d: inside a 3.1 d cutoff they interact with
// U = mu0 m^2 / (4 pi r^3), outside a 2.5 d one not at all.
TEST(ModelBehaviour, DipoleCutoffOfTheSpec) {
  for (double cutoff : {3.1, 2.5}) {
    Spec s = one_sphere_spec();
    s.particles.count = 2;
    s.packing.gravity_m_s2 = 0;
    s.alignment.dipole_cutoff_d = cutoff;
    const Model m = build_model(s);
    const double d = 1e-6, moment = 148.6 * 7500.0 * kPi / 6 * d * d * d, r = 2.8 * d;
    const Vec3 c = Vec3::Constant(50 * d);
    Engine eng(m, state_at_rest(m, {c, c + Vec3(r, 0, 0)}, {Quat::Identity(), Quat::Identity()}), true, false);
    StageTimes times;
    ASSERT_EQ(eng.compute_forces(1e-12, times), "");
    const double want = cutoff > 2.8 ? 1e-7 * moment * moment / (r * r * r) : 0.0;
    EXPECT_NEAR(eng.state().stats.e_dipolar, want, 1e-12 * 1e-7 * moment * moment / (r * r * r)) << "cutoff " << cutoff;
  }
}

}  // namespace
}  // namespace magalign
