// Engine-level physics: conservation laws of the pair loop and the integrator, the field
// pendulum, and a head-on Hertz collision against independent integrations.
#include "engine.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "model.hpp"

namespace magalign {
namespace {

constexpr double kD = 1e-6;

double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1p-53; }

// The Table 1 model for n spheres, in a box so large that no wall is ever reached, without
// gravity. Tests switch off what they do not want.
Model free_space_model(int n) {
  Spec spec;
  spec.particles.count = n;
  Model m = build_model(spec);
  m.gravity = Vec3::Zero();
  m.side = 100 * kD;
  m.walls = box_walls(m.side);
  m.initial_height = 100 * kD;
  m.final_height = 100 * kD;
  return m;
}

State empty_state(const Model& m) {
  return state_at_rest(m, std::vector<Vec3>(m.n_bodies, Vec3::Zero()),
                       std::vector<Quat>(m.n_bodies, Quat::Identity()));
}

const Vec3 kCentre(50 * kD, 50 * kD, 50 * kD);

// A loose cluster of n spheres on a jittered lattice 1.12 d apart around kCentre, closing in
// at about `speed`, with random spins and easy axes: it collides many times within a
// microsecond.
State cluster(const Model& m, double speed, std::uint64_t seed) {
  State s = empty_state(m);
  std::mt19937_64 rng(seed);
  auto jitter = [&](double a) { return a * (2 * uniform(rng) - 1); };
  const int n = m.n_bodies;
  for (int i = 0; i < n; ++i) {
    const Vec3 cell(i % 2, (i / 2) % 2, i / 4);
    const Vec3 lattice = 1.12 * kD * (cell - Vec3(0.5, 0.5, 0.5 * ((n - 1) / 4)));
    s.x[i] = kCentre + lattice + Vec3(jitter(0.04 * kD), jitter(0.04 * kD), jitter(0.04 * kD));
    s.v[i] = -speed * lattice / kD + Vec3(jitter(speed), jitter(speed), jitter(speed));
    s.w[i] = Vec3(jitter(2e6), jitter(2e6), jitter(2e6));
    s.q[i] = random_rotation(uniform(rng), uniform(rng), uniform(rng));
  }
  return s;
}

// The Hertz contact time of two Table 1 spheres at the relative speed v.
double pair_contact_time(const Model& m, double v) {
  const double R = m.sphere_radius[0], mass = m.body_mass[0];
  return HertzContact::contact_time(m.contact.kn, R / 2, mass / 2, v);
}

struct Momenta {
  Vec3 p, l;                 // total linear and angular momentum (about kCentre)
  double p_scale, l_scale;   // sum of the magnitudes of the terms
};

Momenta momenta(const Model& m, const State& s) {
  Momenta r{Vec3::Zero(), Vec3::Zero(), 0, 0};
  for (int b = 0; b < m.n_bodies; ++b) {
    const double mass = m.body_mass[b], inertia = m.body_inertia[b].x();
    const Vec3 arm = s.x[b] - kCentre;
    r.p += mass * s.v[b];
    r.l += mass * arm.cross(s.v[b]) + inertia * s.w[b];
    r.p_scale += mass * s.v[b].norm();
    r.l_scale += mass * arm.norm() * s.v[b].norm() + inertia * s.w[b].norm();
  }
  return r;
}

// The pair loop sees exactly the pairs it should, whatever the Verlet list did: the number
// of overlapping pairs and the dipolar energy of all pairs within the cutoff, by brute force.
void expect_pairs_like_brute_force(const Engine& e, long step) {
  const Model& m = e.model();
  const State& s = e.state();
  long contacts = 0;
  double energy = 0, scale = 0, max_overlap = 0;
  for (int i = 0; i < m.n_bodies; ++i)
    for (int j = i + 1; j < m.n_bodies; ++j) {
      const Vec3 r = s.x[i] - s.x[j];
      const double overlap = m.sphere_radius[i] + m.sphere_radius[j] - r.norm();
      if (overlap > 0) ++contacts;
      max_overlap = std::max(max_overlap, overlap);
      if (!m.dipole_cutoff || r.norm() < *m.dipole_cutoff) {
        const double u = DipoleDipole::evaluate(r, s.ms[i], s.ms[j]).energy;
        energy += u;
        scale += std::abs(u);
      }
    }
  EXPECT_EQ(s.stats.contacts, contacts) << "step " << step;
  // The dipoles are evaluated at the end of each cycle of dipole_every steps.
  if (s.step % m.dipole_every == 0) {
    EXPECT_NEAR(s.stats.e_dipolar, energy, 1e-12 * scale) << "step " << step;
  }
  const Sample o = e.observe(Stage::alignment);
  EXPECT_EQ(o.coordination, 2.0 * contacts / m.n_bodies) << "step " << step;
  EXPECT_NEAR(o.max_overlap_d, max_overlap / m.diameter, 1e-12) << "step " << step;
}

// Frictional contacts (Table 1 mu, k_t, gammas), dipoles with the default 2.5 d cutoff:
// every pair term obeys Newton's third law and torque_i + torque_j + r x F = 0, and the
// kick-drift-kick steps then keep both momenta to round-off.
TEST(EngineConservation, MomentumAndAngularMomentumOfAFrictionalDipolarCluster) {
  const Model m = free_space_model(10);
  ASSERT_TRUE(m.dipole_cutoff.has_value());
  ASSERT_GT(m.contact.mu, 0);
  ASSERT_GT(m.contact.kt, 0);
  Engine e(m, cluster(m, 1.0, 3), true, false);
  const double dt = pair_contact_time(m, 3.0) / 50;
  StageTimes times;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  const Momenta m0 = momenta(m, e.state());
  double max_dp = 0, max_dl = 0, p_scale = m0.p_scale, l_scale = m0.l_scale;
  long contact_steps = 0, sliding_steps = 0;
  const long steps = std::lround(1e-6 / dt);
  for (long k = 0; k < steps; ++k) {
    ASSERT_EQ(e.step(dt, times), "") << "step " << k;
    const Momenta mk = momenta(m, e.state());
    max_dp = std::max(max_dp, (mk.p - m0.p).norm());
    max_dl = std::max(max_dl, (mk.l - m0.l).norm());
    p_scale = std::max(p_scale, mk.p_scale);
    l_scale = std::max(l_scale, mk.l_scale);
    contact_steps += e.state().stats.contacts > 0;
    sliding_steps += e.state().stats.sliding > 0;
    if ((k + 1) % 16 == 0) expect_pairs_like_brute_force(e, k + 1);  // the dipoles every 80 steps
  }
  EXPECT_GT(e.state().neighbours.builds, 3);  // the Verlet list was rebuilt on the way
  std::printf("steps %ld, with contacts %ld, with sliding %ld; |dP|/P_scale %.3g, |dL|/L_scale %.3g\n",
              steps, contact_steps, sliding_steps, max_dp / p_scale, max_dl / l_scale);
  // The cluster really collided, slid and turned.
  EXPECT_GT(contact_steps, steps / 10);
  EXPECT_GT(sliding_steps, 10);
  // Round-off: ~1e-16 per operation, accumulated over 1e4 steps.
  EXPECT_LT(max_dp / p_scale, 1e-12);
  EXPECT_LT(max_dl / l_scale, 1e-12);
}

double total_energy(const Engine& e) {
  const Sample o = e.observe(Stage::alignment);
  return o.ke_trans_J + o.ke_rot_J + o.e_dipolar_J + o.e_elastic_J + o.e_zeeman_J;
}

struct DriftRun {
  double max_dev;     // max |E(t) - E(0)|
  double e0;
  long contact_steps;
};

DriftRun energy_drift(const Model& m, double dt, double duration, bool field) {
  Engine e(m, cluster(m, 1.0, 4), true, field);
  StageTimes times;
  EXPECT_EQ(e.compute_forces(dt, times), "");
  const double e0 = total_energy(e);
  DriftRun r{0, e0, 0};
  const long steps = std::lround(duration / dt);
  const long cycle = std::max(1, m.dipole_every);
  for (long k = 0; k < steps; ++k) {
    const std::string err = e.step(dt, times);
    if (!err.empty()) {
      ADD_FAILURE() << err;
      break;
    }
    // Between cycles the dipole energy is that of the positions now.
    if (e.state().step % cycle == 0) r.max_dev = std::max(r.max_dev, std::abs(total_energy(e) - e0));
    r.contact_steps += e.state().stats.contacts > 0;
  }
  return r;
}

// No friction, no damping, all dipole pairs (no cutoff discontinuity): the scheme is second
// order, so the largest energy error over a fixed time shrinks ~4x per halving of dt; with
// the dipoles every 10 steps (r-RESPA) as well. (Over seeds 1-8 the ratios at these steps lie
// in 3.5 .. 5.2: single worst impacts dominate the maximum, so the band is wide.)
class EngineEnergy : public ::testing::TestWithParam<std::tuple<bool, int>> {};

TEST_P(EngineEnergy, ErrorShrinksFourfoldWhenDtHalves) {
  const auto [field, every] = GetParam();
  Model m = free_space_model(8);
  m.dipole_every = every;
  m.contact.mu = 0, m.contact.kt = 0, m.contact.gamma_n = 0, m.contact.gamma_t = 0;
  m.dipole_cutoff = std::nullopt;
  m.field = Vec3(0, 0, field ? 0.05 : 0.0);
  const double dt0 = pair_contact_time(m, 3.0) / 50;
  const double duration = 0.5e-6;
  double prev = 0;
  std::vector<double> ratios;
  for (int h = 0; h < 3; ++h) {
    const double dt = dt0 / (1 << h);
    const DriftRun r = energy_drift(m, dt, duration, field);
    std::printf("dt %.3g s: max |E - E0| = %.3g J (E0 %.3g J), steps with contacts %ld\n", dt,
                r.max_dev, r.e0, r.contact_steps);
    EXPECT_GT(r.contact_steps, 0);
    if (h > 0) ratios.push_back(prev / r.max_dev);
    prev = r.max_dev;
  }
  for (double q : ratios) {
    EXPECT_GT(q, 3.0);
    EXPECT_LT(q, 5.5);
  }
}

INSTANTIATE_TEST_SUITE_P(Field, EngineEnergy,
                         ::testing::Combine(::testing::Values(false, true), ::testing::Values(1, 10)),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) ? "FieldOn" : "FieldOff") + "_dipoles_every_" +
                                  std::to_string(std::get<1>(info.param));
                         });

// The same with alignment.mean_field on (core/mean_field.hpp): a cutoff beyond the cluster,
// so that no pair crosses it, and the mean field of a column 2 x 2 x 6 d around it, as
// strong as the applied field. Energy and torque of the mean field must match for the error
// to shrink as dt^2.
TEST(EngineEnergy, MeanFieldErrorShrinksFourfoldWhenDtHalves) {
  for (int every : {1, 10}) {
    Model m = free_space_model(8);
    m.dipole_every = every;
    m.contact.mu = 0, m.contact.kt = 0, m.contact.gamma_n = 0, m.contact.gamma_t = 0;
    m.dipole_cutoff = 40 * kD;
    m.mean_field = true;
    set_mean_field_bed(m, 6 * kD);
    m.mean_field_box = BoxMeanField::of_prism(2 * kD, 2 * kD, 6 * kD);
    m.field = Vec3(0, 0, 0.05);
    const double dt0 = pair_contact_time(m, 3.0) / 50;
    double prev = 0;
    for (int h = 0; h < 3; ++h) {
      const double dt = dt0 / (1 << h);
      const DriftRun r = energy_drift(m, dt, 0.5e-6, true);
      std::printf("every %d, dt %.3g s: max |E - E0| = %.3g J (E0 %.3g J)\n", every, dt, r.max_dev, r.e0);
      EXPECT_GT(r.contact_steps, 0);
      if (h > 0) {
        EXPECT_GT(prev / r.max_dev, 3.0) << every;
        EXPECT_LT(prev / r.max_dev, 5.5) << every;
      }
      prev = r.max_dev;
    }
  }
}

// One free sphere whose moment starts 2 degrees off the field: a pendulum of angular
// frequency sqrt(|m| B / I) (SPEC §4 note).
TEST(EngineField, SmallAngleOscillationPeriod) {
  Model m = free_space_model(1);
  const double B = 1.0;
  m.field = Vec3(0, 0, B);
  State s = empty_state(m);
  s.x[0] = kCentre;
  const double theta0 = 2.0 * std::numbers::pi / 180;
  s.q[0] = Quat(Eigen::AngleAxisd(theta0, Vec3::UnitY()));
  Engine e(m, s, false, true);
  const double omega = std::sqrt(m.sphere_moment[0] * B / m.body_inertia[0].x());
  const double period = 2 * std::numbers::pi / omega;
  const double dt = period / 2000;
  StageTimes times;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  auto angle = [&] {
    const Vec3 axis = e.state().q[0] * m.easy_axis_body;
    return std::atan2(axis.x(), axis.z());
  };
  std::vector<double> crossings;
  double prev = angle(), t_prev = 0, amplitude = 0;
  for (long k = 0; k < std::lround(5.3 * period / dt); ++k) {
    ASSERT_EQ(e.step(dt, times), "");
    const double a = angle(), t = e.state().time;
    amplitude = std::max(amplitude, std::abs(a));
    if ((prev > 0) != (a > 0)) crossings.push_back(t_prev + dt * prev / (prev - a));
    prev = a, t_prev = t;
  }
  ASSERT_GE(crossings.size(), 10u);
  const double measured = 2 * (crossings.back() - crossings.front()) / (crossings.size() - 1);
  std::printf("period %.6g s, expected %.6g s (relative %.2e), amplitude %.4f deg\n", measured,
              period, measured / period - 1, amplitude * 180 / std::numbers::pi);
  EXPECT_NEAR(measured / period, 1.0, 0.005);
  EXPECT_NEAR(amplitude, theta0, 1e-3 * theta0);
  // The first zero crossing is at a quarter period.
  EXPECT_NEAR(crossings.front() / period, 0.25, 0.005);
}

// Free spheres spinning about one axis in a zero field (so that their moments follow their
// orientations): each moment turns about it by |w| t, whether it is rotated in vector lanes
// (its half-angle per step in the rotation's series) or by the exact rotation (a spin too fast
// for the series), and a slow sphere's bits do not depend on a fast one beside it.
TEST(EngineRotation, FreeSpinTurnsTheMomentByItsAngleOnEitherPath) {
  const double dt = 1e-10;
  const Quat start = random_rotation(0.3, 0.6, 0.8);
  const Vec3 spin_axis(0.48, 0.6, 0.64);  // unit
  auto run = [&](std::vector<double> rates, long steps) {
    Model m = free_space_model(static_cast<int>(rates.size()));
    m.field = Vec3::Zero();
    State s = empty_state(m);
    for (size_t i = 0; i < rates.size(); ++i) {
      s.x[i] = kCentre + Vec3(3.0 * kD * i, 0, 0);
      s.w[i] = rates[i] * spin_axis;
      s.q[i] = start;
    }
    Engine e(m, s, false, true);
    StageTimes times;
    EXPECT_EQ(e.compute_forces(dt, times), "");
    for (long k = 0; k < steps; ++k) EXPECT_EQ(e.step(dt, times), "");
    return e.state();
  };
  // 1e5 rad/s: 1e-5 rad per step, in the series; 5e8 rad/s: 0.05 rad per step, beyond it.
  const long steps = 400;
  const State alone = run({1e5}, steps), mixed = run({1e5, 5e8}, steps);
  const Vec3 axis0 = start * Vec3::UnitZ();  // the easy axis at the start
  auto expected = [&](double rate) { return Eigen::AngleAxisd(rate * steps * dt, spin_axis) * axis0; };
  for (const State* st : {&alone, &mixed})
    EXPECT_LT((st->ms[0].normalized() - expected(1e5)).norm(), 1e-12);
  EXPECT_LT((mixed.ms[1].normalized() - expected(5e8)).norm(), 1e-9);
  for (int a = 0; a < 4; ++a) EXPECT_EQ(alone.q[0].coeffs()[a], mixed.q[0].coeffs()[a]) << a;
  for (int a = 0; a < 3; ++a) EXPECT_EQ(alone.ms[0][a], mixed.ms[0][a]) << a;
}

// Two spheres approaching head on along x at relative speed v; returns the contact duration
// (from the interpolated instants where the centre distance crosses 2R) and the restitution.
struct Collision {
  double duration, restitution;
};

Collision head_on(const Model& m, double v, double dt, const Vec3& centre = kCentre) {
  State s = empty_state(m);
  const double R = m.sphere_radius[0];
  const double gap0 = 0.01 * kD;
  s.x[0] = centre - Vec3(R + 0.5 * gap0, 0, 0);
  s.x[1] = centre + Vec3(R + 0.5 * gap0, 0, 0);
  s.v[0] = Vec3(0.5 * v, 0, 0);
  s.v[1] = Vec3(-0.5 * v, 0, 0);
  Engine e(m, s, false, false);
  StageTimes times;
  EXPECT_EQ(e.compute_forces(dt, times), "");
  auto gap = [&] { return (e.state().x[1] - e.state().x[0]).norm() - 2 * R; };
  double g_prev = gap(), t_prev = 0, t_in = -1, t_out = -1;
  for (long k = 0; t_out < 0 || e.state().time < t_out + 10 * dt; ++k) {
    if (k > 10 * std::lround(gap0 / v / dt) + 100000) {
      ADD_FAILURE() << "no separation";
      return {0, 0};
    }
    EXPECT_EQ(e.step(dt, times), "");
    const double g = gap(), t = e.state().time;
    if (g_prev > 0 && g <= 0) t_in = t_prev + dt * g_prev / (g_prev - g);
    if (g_prev <= 0 && g > 0) t_out = t_prev + dt * g_prev / (g_prev - g);
    g_prev = g, t_prev = t;
  }
  const double v_out = (e.state().v[1] - e.state().v[0]).x();
  return {t_out - t_in, v_out / v};
}

Model collision_model() {
  Model m = free_space_model(2);
  m.field = Vec3::Zero();
  return m;
}

TEST(EngineCollision, ContactDurationMatchesHertzContactTime) {
  const Model m = collision_model();
  for (double v : {0.5, 4.0}) {
    const double tc = pair_contact_time(m, v);
    const Collision c = head_on(m, v, tc / 200);
    std::printf("v %.2f m/s: contact %.5g s, HertzContact::contact_time %.5g s, restitution %.9f\n",
                v, c.duration, tc, c.restitution);
    EXPECT_NEAR(c.duration / tc, 1.0, 0.02) << "v = " << v;
  }
}

// m_eff x'' = -sqrt(R_eff x) (k_n x + m_eff gamma_n x'), x(0) = 0, x'(0) = v by RK4 with a
// tiny step; returns -x'/v when x comes back to 0.
double rk4_restitution(double kn, double gamma_n, double r_eff, double m_eff, double v) {
  auto acc = [&](double x, double u) {
    return x > 0 ? -std::sqrt(r_eff * x) * (kn * x + m_eff * gamma_n * u) / m_eff : 0.0;
  };
  const double h = HertzContact::contact_time(kn, r_eff, m_eff, v) / 100000;
  double x = 0, u = v;
  for (long k = 0;; ++k) {
    const double k1x = u, k1u = acc(x, u);
    const double k2x = u + 0.5 * h * k1u, k2u = acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = acc(x + h * k3x, u + h * k3u);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    if (k > 0 && xn < 0) return -(u + (un - u) * x / (x - xn)) / v;
    x = xn, u = un;
  }
}

TEST(EngineCollision, RestitutionWithStrongNormalDampingMatchesRK4) {
  Model m = collision_model();
  m.contact.gamma_n = 1.5e16;  // ~3e8 x Table 1: a clearly inelastic contact
  const double v = 2.0;
  const double R = m.sphere_radius[0], mass = m.body_mass[0];
  const double ref = rk4_restitution(m.contact.kn, m.contact.gamma_n, R / 2, mass / 2, v);
  ASSERT_GT(ref, 0.6);
  ASSERT_LT(ref, 0.9);
  const Collision c = head_on(m, v, pair_contact_time(m, v) / 400);
  std::printf("restitution %.6f, RK4 %.6f\n", c.restitution, ref);
  EXPECT_NEAR(c.restitution / ref, 1.0, 0.01);
}

TEST(EngineCollision, DefaultNormalDampingIsPracticallyElastic) {
  Model m = collision_model();
  ASSERT_EQ(m.contact.gamma_n, 5e7);
  const double v = 2.0;
  // The integrator alone changes e by up to ~4e-5 per impact at 50 steps per contact and
  // ~2e-7 at 400 (either sign, by the phase of the first touch in a step), far more than
  // the dashpot takes. The same impact without the dashpot, from the same start, carries the
  // same integrator error: the difference of the two is what the dashpot took.
  const double dt = pair_contact_time(m, v) / 400;
  // Near x = 0, where a step's displacement is resolved to 1e-11 of itself (at kCentre only
  // to 3e-10, which adds noise of the dashpot's size).
  const Vec3 centre(1.5 * kD, 50 * kD, 50 * kD);
  const Collision damped = head_on(m, v, dt, centre);
  m.contact.gamma_n = 0;
  const Collision elastic = head_on(m, v, dt, centre);
  const double ref = rk4_restitution(m.contact.kn, 5e7, m.sphere_radius[0] / 2, m.body_mass[0] / 2, v);
  std::printf("Table 1 gamma_n: restitution %.12f, undamped %.12f: the dashpot took %.4g (RK4 1 - e = %.4g)\n",
              damped.restitution, elastic.restitution, elastic.restitution - damped.restitution, 1 - ref);
  EXPECT_GT(damped.restitution, 0.999999);
  EXPECT_LE(damped.restitution, 1.0 + 1e-6);
  ASSERT_GT(1 - ref, 0);
  EXPECT_NEAR((elastic.restitution - damped.restitution) / (1 - ref), 1.0, 0.03);  // measured 1e-3
}

// A wall is a partner of infinite mass and radius: a sphere dropped on the floor stays in
// contact for the Hertz time with R_eff = R, m_eff = m.
TEST(EngineCollision, FloorImpactLastsTheWallContactTime) {
  Model m = free_space_model(1);
  m.field = Vec3::Zero();
  const double R = m.sphere_radius[0], v = 1.5;
  State s = empty_state(m);
  s.x[0] = Vec3(50 * kD, 50 * kD, R + 0.005 * kD);
  s.v[0] = Vec3(0, 0, -v);
  const double tc = HertzContact::contact_time(m.contact.kn, R, m.body_mass[0], v);
  const double dt = tc / 400;
  Engine e(m, s, false, false);
  StageTimes times;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  double g_prev = e.state().x[0].z() - R, t_prev = 0, t_in = -1, t_out = -1;
  for (long k = 0; t_out < 0 && k < 100000; ++k) {
    ASSERT_EQ(e.step(dt, times), "");
    const double g = e.state().x[0].z() - R, t = e.state().time;
    if (g_prev > 0 && g <= 0) t_in = t_prev + dt * g_prev / (g_prev - g);
    if (g_prev <= 0 && g > 0) t_out = t_prev + dt * g_prev / (g_prev - g);
    g_prev = g, t_prev = t;
  }
  ASSERT_GT(t_in, 0);
  ASSERT_GT(t_out, 0);
  std::printf("floor contact %.5g s, wall contact time %.5g s, rebound %.7f m/s\n", t_out - t_in,
              tc, e.state().v[0].z());
  EXPECT_NEAR((t_out - t_in) / tc, 1.0, 0.02);
  EXPECT_NEAR(e.state().v[0].z() / v, 1.0, 1e-5);
}

// The lid's own velocity enters the dashpot: a lid coming down at 1 m/s on a sphere at rest,
// with strong damping, leaves the sphere at v_lid (1 + e), e from the RK4 reference with
// R_eff = R, m_eff = m at the relative speed |v_lid|.
TEST(EngineCollision, MovingLidImpactWithDampingMatchesRK4) {
  Model m = free_space_model(1);
  m.field = Vec3::Zero();
  m.wall_contact.gamma_n = 1.5e16;
  const double R = m.sphere_radius[0], mass = m.body_mass[0], v_lid = -1.0;
  State s = empty_state(m);
  s.x[0] = Vec3(50 * kD, 50 * kD, 50 * kD);
  s.lid_z = s.x[0].z() + R + 0.005 * kD;
  s.lid_vz = v_lid;
  const double e_ref = rk4_restitution(m.wall_contact.kn, m.wall_contact.gamma_n, R, mass, -v_lid);
  ASSERT_GT(e_ref, 0.6);
  ASSERT_LT(e_ref, 0.95);
  const double dt = HertzContact::contact_time(m.wall_contact.kn, R, mass, -v_lid) / 400;
  Engine e(m, s, false, false);
  StageTimes times;
  ASSERT_EQ(e.compute_forces(dt, times), "");
  bool touched = false;
  for (long k = 0; k < 100000; ++k) {
    ASSERT_EQ(e.step(dt, times), "");
    const double gap = e.state().lid_z - e.state().x[0].z() - R;
    touched = touched || gap < 0;
    if (touched && gap > 0.001 * kD) break;
  }
  ASSERT_TRUE(touched);
  const double e_measured = e.state().v[0].z() / v_lid - 1;
  std::printf("lid restitution %.6f, RK4 %.6f\n", e_measured, e_ref);
  EXPECT_NEAR(e_measured / e_ref, 1.0, 0.01);
}

}  // namespace
}  // namespace magalign
