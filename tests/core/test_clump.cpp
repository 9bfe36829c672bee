// Clumps of spheres: mass properties against closed forms, the rigid-body rotation against
// the theory of the free top, a clump turning in a field, and clumps in the protocol.
#include "clump.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "engine.hpp"
#include "model.hpp"
#include "simulation.hpp"

namespace magalign {
namespace {

constexpr double kD = 1e-6;
constexpr double kPi = std::numbers::pi;
const Vec3 kCentre(50 * kD, 50 * kD, 50 * kD);

ParticlesSpec rod(int n, double spacing) {
  ParticlesSpec p;
  p.shape = n == 2 ? "dimer" : "rod";
  p.rod_spheres = n;
  p.spacing_d = spacing;
  return p;
}

// Spheres of diameter 1 in a line along z, centres z_k: per unit density the long-axis
// moment is n (2/5) m r^2 and the transverse one sum (2/5) m r^2 + m z_k^2, m = pi/6.
void expect_line_of_touching_spheres(const ClumpShape& k, const std::vector<double>& z) {
  const double m = kPi / 6, r2 = 0.25;
  double across = 0;
  for (double zk : z) across += 0.4 * m * r2 + m * zk * zk;
  EXPECT_NEAR(k.volume, z.size() * m, 1e-15);
  EXPECT_NEAR(k.inertia[0], z.size() * 0.4 * m * r2, 1e-15);  // ascending: the long axis first
  EXPECT_NEAR(k.inertia[1], across, 1e-14);
  EXPECT_NEAR(k.inertia[2], across, 1e-14);
  for (size_t i = 0; i < z.size(); ++i) {
    EXPECT_NEAR(std::abs(k.offset[i][0]), std::abs(z[i]), 1e-15);  // on the long (first) axis
    EXPECT_NEAR(k.offset[i].tail<2>().norm(), 0, 1e-15);
  }
  EXPECT_NEAR(std::abs(k.easy_axis[0]), 1, 1e-15);  // default: along the line
}

TEST(ClumpInertia, TouchingDimerIsTwoSpheresAndTheParallelAxisTheorem) {
  expect_line_of_touching_spheres(clump_shape(rod(2, 1.0)), {-0.5, 0.5});
}

TEST(ClumpInertia, RodOfFiveIsFiveSpheresAndTheParallelAxisTheorem) {
  expect_line_of_touching_spheres(clump_shape(rod(5, 1.0)), {-2, -1, 0, 1, 2});
}

// Two unit spheres (r = 1/2) with centres s < 1 apart: their union is two spheres each cut
// by the mid plane. Per cut sphere, with u the height from its centre, u in [-s/2, r]:
// V = int pi (r^2 - u^2), I_long = int pi (r^2 - u^2)^2 / 2, and about the centre of the
// union I_across = int pi (r^2 - u^2) [(r^2 - u^2) / 4 + (u + s/2)^2]; the integrands are
// polynomials of degree 4, which three-point Gauss-Legendre integrates exactly.
TEST(ClumpInertia, OverlappingDimerCountsTheLensOnce) {
  for (double s : {0.3, 0.5, 0.8}) {
    const double r = 0.5, a = -s / 2, b = r;
    const double node[3] = {-std::sqrt(0.6), 0, std::sqrt(0.6)}, weight[3] = {5.0 / 9, 8.0 / 9, 5.0 / 9};
    double v = 0, i_long = 0, i_across = 0;
    for (int k = 0; k < 3; ++k) {
      const double u = 0.5 * (a + b) + 0.5 * (b - a) * node[k], w = 0.5 * (b - a) * weight[k];
      const double disc = kPi * (r * r - u * u);
      v += w * disc;
      i_long += w * disc * (r * r - u * u) / 2;
      i_across += w * disc * ((r * r - u * u) / 4 + (u + s / 2) * (u + s / 2));
    }
    const ClumpShape k = clump_shape(rod(2, s));
    EXPECT_NEAR(k.volume / (2 * v), 1, 2e-6) << "s = " << s;
    EXPECT_NEAR(k.inertia[0] / (2 * i_long), 1, 2e-6) << "s = " << s;
    EXPECT_NEAR(k.inertia[1] / (2 * i_across), 1, 2e-6) << "s = " << s;
    EXPECT_NEAR(k.inertia[2] / (2 * i_across), 1, 2e-6) << "s = " << s;
    EXPECT_NEAR(std::abs(k.offset[0][0]), s / 2, 1e-6);
  }
}

// The easy axis is given in the shape frame and turns with the shape into the principal one.
TEST(ClumpInertia, EasyAxisAcrossARodStaysAcrossIt) {
  ParticlesSpec p = rod(4, 0.5);
  p.easy_axis_body = {1, 0, 0};
  const ClumpShape k = clump_shape(p);
  EXPECT_NEAR(k.easy_axis[0], 0, 1e-12);  // the long axis is the first principal one
  EXPECT_NEAR(k.easy_axis.norm(), 1, 1e-15);
}

// An asymmetric body: three spheres, not touching one another, of two sizes.
ParticlesSpec asymmetric() {
  ParticlesSpec p;
  p.shape = "custom";
  p.custom_spheres = {{{-0.5, 0, 0}, 0.5}, {{0.5, 0, 0}, 0.5}, {{0, 0.9, 0}, 0.35}};
  return p;
}

// One body of the given shape alone in free space (no gravity, no walls in reach).
struct OneBody {
  Model m;
  std::unique_ptr<Engine> e;
  OneBody(const ParticlesSpec& p, const Vec3& field, const Vec3& lb, const Quat& q) {
    Spec spec;
    spec.particles = p;
    spec.particles.count = 1;
    m = build_model(spec);
    m.gravity = Vec3::Zero();
    m.side = m.initial_height = m.final_height = 100 * kD;
    m.walls = box_walls(m.side);
    m.field = field;
    State s = state_at_rest(m, {kCentre}, {q});
    s.lb[0] = lb;
    s.w[0] = q * m.body_inertia[0].cwiseInverse().cwiseProduct(lb);
    e = std::make_unique<Engine>(m, std::move(s), false, field.norm() > 0);
    StageTimes t;
    EXPECT_EQ(e->compute_forces(1e-12, t), "");
  }
  std::string step(double dt) {
    StageTimes t;
    return e->step(dt, t);
  }
  const State& s() const { return e->state(); }
  double energy() const { return e->observe(Stage::alignment).ke_rot_J; }
  Vec3 l_world() const { return s().q[0] * s().lb[0]; }
};

// K(k) by the arithmetic-geometric mean: K = pi / (2 agm(1, sqrt(1 - k^2))).
double elliptic_k(double k2) {
  double a = 1, b = std::sqrt(1 - k2);
  for (int i = 0; i < 40; ++i) {
    const double an = 0.5 * (a + b);
    b = std::sqrt(a * b), a = an;
  }
  return kPi / (2 * a);
}

// Near the intermediate axis the free asymmetric top flips over and back with the period
// of the Jacobi functions, T = 4 K(k) / lambda (Landau & Lifshitz, Mechanics §37): for
// I1 < I2 < I3 and L^2 > 2 E I2, lambda^2 = (I3 - I2)(L^2 - 2 E I1) / (I1 I2 I3) and
// k^2 = (I2 - I1)(2 E I3 - L^2) / ((I3 - I2)(L^2 - 2 E I1)). Energy and |L| stay put.
TEST(ClumpRotation, TorqueFreeAsymmetricTopFlipsWithTheEllipticPeriod) {
  const ParticlesSpec p = asymmetric();
  Spec spec;
  spec.particles = p;
  const Vec3 I = build_model(spec).body_inertia[0];
  ASSERT_LT(I[0] * 1.05, I[1]);
  ASSERT_LT(I[1] * 1.05, I[2]);
  const double w0 = 1e6;  // rad/s
  const Vec3 lb = I.cwiseProduct(Vec3(0.0, w0, 0.12 * w0));
  OneBody b(p, Vec3::Zero(), lb, random_rotation(0.3, 0.6, 0.9));
  const double L2 = lb.squaredNorm(), E = 0.5 * lb.dot(I.cwiseInverse().cwiseProduct(lb));
  ASSERT_GT(L2, 2 * E * I[1]);
  const double lambda = std::sqrt((I[2] - I[1]) * (L2 - 2 * E * I[0]) / (I[0] * I[1] * I[2]));
  const double k2 = (I[1] - I[0]) * (2 * E * I[2] - L2) / ((I[2] - I[1]) * (L2 - 2 * E * I[0]));
  const double period = 4 * elliptic_k(k2) / lambda;

  const double dt = 0.005 / w0;
  const Vec3 l0 = b.l_world();
  double e_err = 0, l_err = 0;
  std::vector<double> downs;  // times L_2 (body) turns from + to -: once per period
  double prev = b.s().lb[0][1];
  for (long n = 1; n * dt < 3.2 * period; ++n) {
    ASSERT_EQ(b.step(dt), "");
    const double now = b.s().lb[0][1];
    if (prev > 0 && now <= 0) downs.push_back((n - now / (now - prev)) * dt);
    prev = now;
    e_err = std::max(e_err, std::abs(b.energy() / E - 1));
    l_err = std::max(l_err, (b.l_world() - l0).norm() / l0.norm());
  }
  ASSERT_GE(downs.size(), 3u);
  const double measured = (downs.back() - downs.front()) / (downs.size() - 1);
  std::printf("flip period %.6g s, theory %.6g s (k^2 = %.4f), rel. error %.2e; max energy error %.2e, "
              "max |dL|/|L| %.2e\n", measured, period, k2, measured / period - 1, e_err, l_err);
  EXPECT_NEAR(measured / period, 1, 1e-3);
  EXPECT_LT(e_err, 1e-4);
  EXPECT_LT(l_err, 1e-12);
}

// The energy error of the splitting is second order: it shrinks fourfold as dt halves.
TEST(ClumpRotation, AsymmetricTopEnergyErrorShrinksFourfoldWhenDtHalves) {
  const ParticlesSpec p = asymmetric();
  Spec spec;
  spec.particles = p;
  const Vec3 I = build_model(spec).body_inertia[0];
  const Vec3 lb = I.cwiseProduct(Vec3(0.4e6, 1e6, 0.7e6));
  auto max_error = [&](double dt) {
    OneBody b(p, Vec3::Zero(), lb, Quat::Identity());
    const double E = b.energy();
    double err = 0;
    for (long n = 0; n * dt < 20e-6; ++n) {
      EXPECT_EQ(b.step(dt), "");
      err = std::max(err, std::abs(b.energy() / E - 1));
    }
    return err;
  };
  const double e1 = max_error(0.02e-6), e2 = max_error(0.01e-6);
  std::printf("max energy error %.3e at dt, %.3e at dt/2: ratio %.2f\n", e1, e2, e1 / e2);
  EXPECT_NEAR(e1 / e2, 4, 0.4);
}

// A symmetric top (a dimer): its axis keeps its angle to L and circles L at
// Omega = |L| / I_across.
TEST(ClumpRotation, TorqueFreeDimerPrecessesAtLOverIAcross) {
  const ParticlesSpec p = rod(2, 1.0);
  Spec spec;
  spec.particles = p;
  const Vec3 I = build_model(spec).body_inertia[0];  // I[0] about the axis
  const Vec3 lb = I.cwiseProduct(Vec3(3e6, 0.5e6, 0));
  OneBody b(p, Vec3::Zero(), lb, Quat::Identity());
  const Vec3 l = b.l_world().normalized();
  auto axis = [&] { return Vec3(b.s().q[0] * Vec3::UnitX()); };
  const double cone = l.dot(axis());
  const Vec3 e1 = (axis() - cone * l).normalized(), e2 = l.cross(e1);
  const double omega = lb.norm() / I[1], dt = 0.002 / omega;
  double phase = 0, prev = 0, cone_err = 0;
  const long steps = std::lround(2 * 2 * kPi / omega / dt);
  for (long n = 0; n < steps; ++n) {
    ASSERT_EQ(b.step(dt), "");
    const Vec3 a = axis();
    const double angle = std::atan2(a.dot(e2), a.dot(e1));
    phase += std::remainder(angle - prev, 2 * kPi);
    prev = angle;
    cone_err = std::max(cone_err, std::abs(l.dot(a) - cone));
  }
  const double rate = phase / (steps * dt);
  std::printf("precession rate %.8g rad/s, theory %.8g, rel. error %.2e; cone angle drift %.2e\n", rate,
              omega, rate / omega - 1, cone_err);
  EXPECT_NEAR(rate / omega, 1, 1e-5);
  EXPECT_LT(cone_err, 1e-6);
}

// A rod with its easy axis along it, at right angles to the field, swings about an axis
// across it like a pendulum: it first reaches the field after a quarter period,
// t = K(sin^2 45°) sqrt(I_across / (|m| B)).
TEST(ClumpField, RodTurnsItsEasyAxisToTheFieldInAQuarterPeriod) {
  const ParticlesSpec p = rod(4, 0.6);
  const double B = 1.0;
  OneBody b(p, Vec3(B, 0, 0), Vec3::Zero(), Quat(Eigen::AngleAxisd(-kPi / 2, Vec3::UnitY())));
  const Model& m = b.m;
  ASSERT_NEAR((b.s().q[0] * m.easy_axis_body).dot(Vec3::UnitZ()), 1, 1e-12);
  double moment = 0;
  for (double mk : m.sphere_moment) moment += mk;
  EXPECT_NEAR(moment / (m.body_mass[0] * 148.6), 1, 1e-12);  // sigma x mass, shared by volume
  const double quarter = elliptic_k(0.5) * std::sqrt(m.body_inertia[0][1] / (moment * B));
  const double dt = quarter / 2000;
  double best = -1, t_best = 0;
  for (long n = 1; n * dt < 1.5 * quarter; ++n) {
    ASSERT_EQ(b.step(dt), "");
    const double c = (b.s().q[0] * m.easy_axis_body).dot(Vec3::UnitX());
    if (c > best) best = c, t_best = n * dt;
  }
  std::printf("cos phi reaches %.8f at %.6g s, quarter period %.6g s\n", best, t_best, quarter);
  EXPECT_GT(best, 1 - 1e-6);
  EXPECT_NEAR(t_best / quarter, 1, 2e-3);
}

// A custom clump of one sphere is a sphere: a colliding, magnetic, frictional cluster of
// them follows the trajectory of the same cluster of spheres. Only the rotation update
// differs (the splitting's O(dt^3) per step at 2e6 rad/s, then grown by the collisions):
// the gap stays below 1e-8 d, while a wrong force or torque sum would show at once.
TEST(ClumpEngine, OneSphereClumpFollowsTheSphereTrajectory) {
  const int n = 8;
  Spec spec;
  spec.particles.count = n;
  Spec clumps = spec;
  clumps.particles.shape = "custom";
  clumps.particles.custom_spheres = {{{0.2, -0.1, 0.3}, 0.5}};  // moved to the origin
  std::vector<Model> models = {build_model(spec), build_model(clumps)};
  std::vector<std::unique_ptr<Engine>> engines;
  for (Model& m : models) {
    m.gravity = Vec3::Zero();
    m.side = m.initial_height = m.final_height = 100 * kD;
    m.walls = box_walls(m.side);
    m.field = Vec3(0, 0.5, 0.5);
  }
  ASSERT_NEAR(models[1].body_inertia[0][0] / models[0].body_inertia[0][0], 1, 1e-15);
  ASSERT_EQ(models[1].sphere_offset[0].norm(), 0);
  models[1].easy_axis_body = models[0].easy_axis_body;  // any frame is principal for a sphere
  for (Model& m : models) {
    std::mt19937_64 rng(7);
    auto u = [&] { return static_cast<double>(rng() >> 11) * 0x1p-53; };
    State s = state_at_rest(m, std::vector<Vec3>(n, kCentre), std::vector<Quat>(n, Quat::Identity()));
    for (int i = 0; i < n; ++i) {
      const Vec3 cell(i % 2, (i / 2) % 2, i / 4);
      const Vec3 lattice = 1.1 * kD * (cell - Vec3(0.5, 0.5, 0.5));
      s.x[i] = kCentre + lattice;
      s.v[i] = -1.0 * lattice / kD + Vec3(u() - 0.5, u() - 0.5, u() - 0.5);
      s.w[i] = 2e6 * Vec3(u() - 0.5, u() - 0.5, u() - 0.5);
      s.q[i] = random_rotation(u(), u(), u());
      if (!s.lb.empty()) s.lb[i] = m.body_inertia[i].cwiseProduct(s.q[i].conjugate() * s.w[i]);
    }
    engines.push_back(std::make_unique<Engine>(m, std::move(s), true, true));
  }
  StageTimes t;
  long contacts = 0;
  for (auto& e : engines) ASSERT_EQ(e->compute_forces(models[0].dt_alignment, t), "");
  double dx = 0, dw = 0, dq = 0;
  for (long step = 0; step < 3000; ++step) {
    for (auto& e : engines) ASSERT_EQ(e->step(models[0].dt_alignment, t), "");
    contacts += engines[0]->state().stats.contacts;
    const State &a = engines[0]->state(), &b = engines[1]->state();
    for (int i = 0; i < n; ++i) {
      dx = std::max(dx, (a.x[i] - b.x[i]).norm() / kD);
      dw = std::max(dw, (a.w[i] - b.w[i]).norm() / 1e6);
      dq = std::max(dq, (a.q[i] * models[0].easy_axis_body - b.q[i] * models[1].easy_axis_body).norm());
    }
  }
  std::printf("over 3000 steps (%ld sphere contacts): max |dx| %.2e d, |dw| %.2e Mrad/s, |d easy axis| %.2e\n",
              contacts, dx, dw, dq);
  EXPECT_GT(contacts, 100);
  EXPECT_LT(dx, 1e-7);
  EXPECT_LT(dw, 1e-4);
  EXPECT_LT(dq, 1e-5);
}

// A small bed of clumps through both stages: placed without overlap in random orientations,
// packed and aligned; its packing refuses another shape or other spheres by name.
Spec small_rod_spec() {
  Spec s;
  s.particles.count = 24;
  s.particles.shape = "rod";
  s.particles.rod_spheres = 3;
  s.particles.spacing_d = 0.7;
  s.container.side_d = 5;
  s.container.initial_height_d = 20;
  s.packing.settle_max_us = 2;
  s.alignment.duration_us = 0.05;
  return s;
}

TEST(ClumpSimulation, PlacementKeepsSpheresApartAndTurnsTheClumps) {
  const Spec spec = small_rod_spec();
  Simulation sim(spec);
  const Model m = build_model(spec);
  const State& s = sim.engine().state();
  ASSERT_EQ(m.n_spheres, 72);
  const Frame f = sim.frame();
  ASSERT_EQ(f.centre_m.size(), 72u);
  double closest = INFINITY, wall = INFINITY;
  for (int i = 0; i < m.n_spheres; ++i) {
    const Vec3 a(f.centre_m[i][0], f.centre_m[i][1], f.centre_m[i][2]);
    wall = std::min({wall, a.x(), a.y(), a.z(), m.side - a.x(), m.side - a.y(), m.initial_height - a.z()});
    for (int j = i + 1; j < m.n_spheres; ++j)
      if (f.body[i] != f.body[j])
        closest = std::min(closest, (a - Vec3(f.centre_m[j][0], f.centre_m[j][1], f.centre_m[j][2])).norm());
  }
  EXPECT_GE(closest, 1.05 * kD * (1 - 1e-12));
  EXPECT_GE(wall, 0.55 * kD * (1 - 1e-12));
  double mean_cos = 0;  // of the rods' axes with z: 1/2 for random orientations
  for (const Quat& q : s.q) mean_cos += std::abs((q * m.easy_axis_body).z()) / m.n_bodies;
  EXPECT_NEAR(mean_cos, 0.5, 0.15);
}

TEST(ClumpSimulation, RodsPackAlignAndTheirPackingRefusesAnotherShape) {
  const Spec spec = small_rod_spec();
  Simulation sim(spec);
  const RunResult r = sim.run();
  ASSERT_EQ(r.status, RunStatus::completed) << r.reason;
  EXPECT_GT(sim.summary().alpha_final, sim.summary().alpha_initial);
  EXPECT_NEAR(sim.summary().packing_fraction_lid, 3.4 / 7.5, 1e-9);  // the union volume, not the sum of spheres

  Spec other = spec;
  other.particles.shape = "dimer";
  try {
    Simulation::from_packing(other, sim.packing());
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particles.shape"), std::string::npos) << e.what();
  }
  other = spec;
  other.particles.spacing_d = 0.8;
  try {
    Simulation::from_packing(other, sim.packing());
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particles.spacing_d"), std::string::npos) << e.what();
  }
  other = spec;  // the easy axis plays no part in stage 1: the packing serves
  other.particles.easy_axis_body = {1, 0, 0};
  EXPECT_NO_THROW(Simulation::from_packing(other, sim.packing()));
  const Frame f = Simulation::packing_frame(sim.packing());
  EXPECT_EQ(f.centre_m.size(), 72u);
}

// A checkpoint of a clump run resumes bit for bit (angular momenta included).
TEST(ClumpSimulation, ResumeMidAlignmentEqualsAStraightRun) {
  const Spec spec = small_rod_spec();
  Simulation straight(spec);
  ASSERT_EQ(straight.run().status, RunStatus::completed);
  Simulation part(spec);
  Hooks h;
  long polls = 0;
  h.stop_requested = [&] { return part.stage() == Stage::alignment && ++polls > 5; };
  ASSERT_EQ(part.run(h).status, RunStatus::cancelled);
  Simulation resumed = Simulation::resume(spec, part.checkpoint());
  ASSERT_EQ(resumed.run().status, RunStatus::completed);
  EXPECT_EQ(resumed.summary().alpha_final, straight.summary().alpha_final);
  EXPECT_EQ(resumed.series(Stage::alignment).back().ke_rot_J, straight.series(Stage::alignment).back().ke_rot_J);
}

}  // namespace
}  // namespace magalign
