// Two-body reference values for HertzContact (SPEC §4, paper eq. 6): every expected number
// is written out from the formula, never taken from another call of the evaluator.
#include "hertz_contact.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace magalign {
namespace {

// Table 1 particles: d = 1 um, rho = 7.5 g/cm^3.
constexpr double kR = 0.5e-6;
const double kMass = 7500.0 * std::numbers::pi / 6.0 * 1e-18;
constexpr double kKn = 0.733 * 150e9;
constexpr double kKt = 2.0 / 3.0 * kKn;

// Dashpots large enough to be of the same order as the springs, so that each term shows
// in the force at double precision.
HertzContact::Params test_params(double mu = 0.3) {
  HertzContact::Params p;
  p.kn = kKn;
  p.kt = kKt;
  p.gamma_n = 1e16;
  p.gamma_t = 3e15;
  p.mu = mu;
  return p;
}

HertzContact::Input pair_input(const Vec3& n, double delta) {
  HertzContact::Input c;
  c.n = n;
  c.delta = delta;
  c.lever_i = kR - 0.5 * delta;
  c.lever_j = kR - 0.5 * delta;
  c.r_eff = kR / 2;
  c.m_eff = kMass / 2;
  c.v_i = c.v_j = c.w_i = c.w_j = Vec3::Zero();
  return c;
}

const Vec3 kN = Vec3(1, 2, 2) / 3.0;   // a generic unit normal
const Vec3 kT1 = Vec3(2, 1, -2) / 3.0; // unit, perpendicular to kN
const Vec3 kT2 = Vec3(2, -2, 1) / 3.0; // unit, perpendicular to kN and kT1

// |a - b| <= rel * scale, with a readable failure message.
void expect_vec_near(const Vec3& a, const Vec3& b, double tol, const char* what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": got " << a.transpose() << ", expected "
                                 << b.transpose();
}

TEST(HertzContact, NormalForceAtRest) {
  const double delta = 2e-9;  // 0.002 d
  auto c = pair_input(kN, delta);
  Vec3 h = Vec3::Zero();
  const auto res = HertzContact::evaluate(test_params(), c, h, 1e-11);
  const double expected = std::sqrt(delta * kR / 2) * kKn * delta;  // N
  expect_vec_near(res.force, expected * kN, 1e-13 * expected, "force");
  EXPECT_NEAR(res.normal_force, expected, 1e-13 * expected);
  EXPECT_EQ(res.torque_i.norm(), 0.0);
  EXPECT_EQ(res.torque_j.norm(), 0.0);
  EXPECT_FALSE(res.sliding);
  EXPECT_EQ(h.norm(), 0.0);  // no tangential motion: the spring stays unstretched
}

// The resting overlap carries the load, and the stiffness there is the slope of the force
// (a central difference of the Hertz law).
TEST(HertzContact, RestingOverlapAndItsStiffness) {
  const double r_eff = kR / 2, load = 3e-9;  // N
  const auto rest = HertzContact::at_rest(kKn, r_eff, load);
  auto force = [&](double delta) { return kKn * std::sqrt(r_eff) * std::pow(delta, 1.5); };
  EXPECT_NEAR(force(rest.overlap), load, 1e-12 * load);
  const double h = 1e-4 * rest.overlap;
  const double slope = (force(rest.overlap + h) - force(rest.overlap - h)) / (2 * h);
  EXPECT_NEAR(rest.stiffness, slope, 1e-7 * slope);
}

TEST(HertzContact, TangentialSpringForceOfAGivenHistory) {
  const double delta = 2e-9;
  auto c = pair_input(kN, delta);
  const Vec3 h0 = 3e-10 * kT1;
  Vec3 h = h0;
  // dt = 0 keeps the history as given; mu large: no Coulomb cap.
  const auto res = HertzContact::evaluate(test_params(10.0), c, h, 0.0);
  const double hertz = std::sqrt(delta * kR / 2);
  const Vec3 ft = -hertz * kKt * h0;
  const Vec3 fn = hertz * kKn * delta * kN;
  expect_vec_near(res.force, fn + ft, 1e-13 * fn.norm(), "force");
  EXPECT_NEAR((res.force - res.force.dot(kN) * kN).norm(), kKt * hertz * h0.norm(),
              1e-12 * kKt * hertz * h0.norm());
  EXPECT_FALSE(res.sliding);
  expect_vec_near(h, h0, 1e-25, "history");
}

TEST(HertzContact, HistoryAccumulatesTangentialSlipTimesDt) {
  const double delta = 2e-9, dt = 1e-11;
  auto c = pair_input(kN, delta);
  c.v_i = 0.4 * kT1 - 0.1 * kN;  // approaching a little and sliding along kT1
  c.v_j = -0.2 * kT2;
  Vec3 h = 1e-12 * kT2;
  HertzContact::evaluate(test_params(10.0), c, h, dt);
  // v_t = 0.4 t1 + 0.2 t2; the normal part does not enter the spring.
  expect_vec_near(h, 1e-12 * kT2 + dt * (0.4 * kT1 + 0.2 * kT2), 1e-24, "history");
}

TEST(HertzContact, NormalDashpot) {
  const double delta = 2e-9, vn = -0.7;  // approaching at 0.7 m/s
  auto c = pair_input(kN, delta);
  c.v_i = 0.5 * vn * kN;
  c.v_j = -0.5 * vn * kN;
  Vec3 h = Vec3::Zero();
  auto p = test_params();
  p.gamma_n = 1e17;
  const auto res = HertzContact::evaluate(p, c, h, 1e-11);
  const double hertz = std::sqrt(delta * kR / 2);
  const double spring = hertz * kKn * delta;
  const double dashpot = -hertz * (kMass / 2) * p.gamma_n * vn;  // > 0: resists the approach
  ASSERT_GT(dashpot, 0.1 * spring);  // both terms matter at this gamma_n
  expect_vec_near(res.force, (spring + dashpot) * kN, 1e-13 * spring, "force");
  // Separating at the same speed: the dashpot pulls back.
  c.v_i = -c.v_i, c.v_j = -c.v_j;
  const auto sep = HertzContact::evaluate(p, c, h, 1e-11);
  expect_vec_near(sep.force, (spring - dashpot) * kN, 1e-13 * spring, "force separating");
}

TEST(HertzContact, TangentialDashpot) {
  const double delta = 2e-9;
  auto c = pair_input(kN, delta);
  c.v_i = 0.3 * kT1;
  c.v_j = -0.1 * kT2;
  Vec3 h = Vec3::Zero();
  auto p = test_params(10.0);
  // dt = 0: the spring does not stretch, only the dashpot acts.
  const auto res = HertzContact::evaluate(p, c, h, 0.0);
  const double hertz = std::sqrt(delta * kR / 2);
  const Vec3 ft = -hertz * (kMass / 2) * p.gamma_t * (0.3 * kT1 + 0.1 * kT2);
  const Vec3 fn = hertz * kKn * delta * kN;
  expect_vec_near(res.force, fn + ft, 1e-13 * fn.norm(), "force");
  EXPECT_FALSE(res.sliding);
}

TEST(HertzContact, SlipAtTheCoulombLimitAndRescaledHistory) {
  const double delta = 2e-9, dt = 1e-11, mu = 0.3;
  auto c = pair_input(kN, delta);
  c.v_i = 0.5 * kT1 - 0.05 * kN;
  c.v_j = 0.2 * kT2;
  const Vec3 h0 = 2e-9 * kT2;  // a long spring: far beyond the cap
  Vec3 h = h0;
  auto p = test_params(mu);
  const auto res = HertzContact::evaluate(p, c, h, dt);

  const double hertz = std::sqrt(delta * kR / 2);
  const Vec3 vt = 0.5 * kT1 - 0.2 * kT2;
  const double vn = -0.05;
  const Vec3 fn = hertz * (kKn * delta - (kMass / 2) * p.gamma_n * vn) * kN;
  const Vec3 trial = -hertz * (kKt * (h0 + vt * dt) + (kMass / 2) * p.gamma_t * vt);
  ASSERT_GT(trial.norm(), 2 * mu * fn.norm());
  const Vec3 capped = mu * fn.norm() * trial.normalized();

  EXPECT_TRUE(res.sliding);
  EXPECT_NEAR(res.normal_force, fn.norm(), 1e-13 * fn.norm());
  const Vec3 ft = res.force - res.force.dot(kN) * kN;
  EXPECT_NEAR(ft.norm(), mu * fn.norm(), 1e-12 * fn.norm());
  expect_vec_near(res.force, fn + capped, 1e-12 * fn.norm(), "force");

  // The rescaled spring, with the same slip velocity, gives the capped force by itself
  // (no cap applied: mu huge, dt = 0 so the spring does not grow again).
  EXPECT_NEAR(h.dot(kN), 0.0, 1e-12 * h.norm());
  auto p_free = p;
  p_free.mu = 1e6;
  Vec3 h2 = h;
  const auto again = HertzContact::evaluate(p_free, c, h2, 0.0);
  EXPECT_FALSE(again.sliding);
  expect_vec_near(again.force, fn + capped, 1e-12 * fn.norm(), "force of the rescaled history");
}

TEST(HertzContact, HistoryRotatedIntoTheNewTangentPlaneKeepsItsLength) {
  const double delta = 2e-9;
  // A spring laid down in an earlier tangent plane: it has a component along today's n.
  const Vec3 h0 = 4e-10 * kT1 + 1.5e-10 * kN - 1e-10 * kT2;
  Vec3 h = h0;
  auto c = pair_input(kN, delta);
  HertzContact::evaluate(test_params(10.0), c, h, 0.0);
  EXPECT_NEAR(h.dot(kN), 0.0, 1e-14 * h0.norm());
  EXPECT_NEAR(h.norm(), h0.norm(), 1e-14 * h0.norm());
  const Vec3 dir = (4e-10 * kT1 - 1e-10 * kT2).normalized();  // projection, then rescaled
  expect_vec_near(h, h0.norm() * dir, 1e-14 * h0.norm(), "rotated history");
}

TEST(HertzContact, TorquesFromTheTangentialForce) {
  const double delta = 3e-9, dt = 1e-11;
  auto c = pair_input(kN, delta);
  c.v_i = 0.2 * kT1;
  Vec3 h = 1e-10 * kT2;
  auto p = test_params(10.0);
  p.gamma_t = 0;  // spring only: F_t = -sqrt(delta R) k_t (h + v_t dt)
  const auto res = HertzContact::evaluate(p, c, h, dt);
  const double hertz = std::sqrt(delta * kR / 2);
  const Vec3 ft = -hertz * kKt * (1e-10 * kT2 + 0.2 * dt * kT1);
  const double lever = kR - 0.5 * delta;
  const Vec3 expected = -lever * kN.cross(ft);
  const double scale = lever * ft.norm();
  expect_vec_near(res.torque_i, expected, 1e-12 * scale, "torque_i");
  expect_vec_near(res.torque_j, expected, 1e-12 * scale, "torque_j");
}

// For a pair at r = (R_i + R_j - delta) n with levers R - delta/2, the contact changes the
// total angular momentum by torque_i + torque_j + r x F = (l_i + l_j) n x F_n = 0.
TEST(HertzContact, PairTorquesConserveAngularMomentum) {
  const double ri = 0.5e-6, rj = 0.8e-6, delta = 3e-9;
  const double mi = kMass, mj = kMass * std::pow(rj / ri, 3);
  HertzContact::Input c;
  c.n = kN;
  c.delta = delta;
  c.lever_i = ri - 0.5 * delta;
  c.lever_j = rj - 0.5 * delta;
  c.r_eff = ri * rj / (ri + rj);
  c.m_eff = mi * mj / (mi + mj);
  c.v_i = Vec3(0.3, -0.2, 0.1);
  c.v_j = Vec3(-0.1, 0.4, 0.05);
  c.w_i = Vec3(2e5, -1e5, 3e5);
  c.w_j = Vec3(-4e5, 1e5, 2e5);
  Vec3 h = 2e-10 * kT1 + 1e-10 * kT2;
  const auto p = test_params(0.3);
  Vec3 h_copy = h;
  const auto res = HertzContact::evaluate(p, c, h_copy, 1e-11);
  const Vec3 r = (ri + rj - delta) * kN;
  const Vec3 sum = res.torque_i + res.torque_j + r.cross(res.force);
  const double scale = r.norm() * res.force.norm();
  EXPECT_LE(sum.norm(), 1e-14 * scale) << sum.transpose();

  // The test can tell: with the levers at the full radii the sum is delta n x F_t.
  c.lever_i = ri, c.lever_j = rj;
  h_copy = h;
  const auto off = HertzContact::evaluate(p, c, h_copy, 1e-11);
  const Vec3 ft = off.force - off.force.dot(kN) * kN;
  const Vec3 sum_off = off.torque_i + off.torque_j + r.cross(off.force);
  EXPECT_NEAR(sum_off.norm(), delta * ft.norm(), 1e-6 * delta * ft.norm());
}

TEST(HertzContact, ElasticEnergy) {
  const double delta = 5e-9;
  auto c = pair_input(kN, delta);
  Vec3 h = Vec3::Zero();
  const auto res = HertzContact::evaluate(test_params(), c, h, 0.0);
  const double r_eff = kR / 2;
  const double hertz_energy = 0.4 * kKn * std::sqrt(r_eff) * std::pow(delta, 2.5);
  EXPECT_NEAR(res.energy, hertz_energy, 1e-13 * hertz_energy);
  // Plus the tangential spring (1/2) k_t sqrt(delta R) |s|^2.
  Vec3 h2 = 1e-10 * kT1;
  const auto res2 = HertzContact::evaluate(test_params(10.0), c, h2, 0.0);
  const double spring = 0.5 * kKt * std::sqrt(delta * r_eff) * 1e-20;
  EXPECT_NEAR(res2.energy, hertz_energy + spring, 1e-13 * hertz_energy);
}

// A wall is a partner of infinite mass and radius: R_eff = R_i, m_eff = m_i, lever_j = 0,
// and the wall's own velocity. Here the lid (above the sphere, n = -z) moves down.
TEST(HertzContact, WallContactWithMovingLid) {
  const double delta = 2e-9, dt = 1e-11;
  HertzContact::Input c;
  c.n = Vec3(0, 0, -1);
  c.delta = delta;
  c.lever_i = kR - 0.5 * delta;
  c.lever_j = 0;
  c.r_eff = kR;
  c.m_eff = kMass;
  c.v_i = Vec3(0.2, 0, 0.1);
  c.v_j = Vec3(0, 0, -0.5);  // lid velocity
  c.w_i = Vec3(0, 3e5, 0);
  c.w_j = Vec3(1e9, 1e9, 1e9);  // ignored: lever_j = 0
  Vec3 h = Vec3::Zero();
  auto p = test_params(10.0);
  const auto res = HertzContact::evaluate(p, c, h, dt);
  // v_r = v_i - v_lid - l_i w_i x n = (0.2, 0, 0.6) + (3e5 l_i, 0, 0):
  // v_n = (0, 0, 0.6) (closing on the lid), v_t = (0.2 + 3e5 l_i, 0, 0).
  const double li = c.lever_i;
  const Vec3 vt(0.2 + 3e5 * li, 0, 0);
  const double hertz = std::sqrt(delta * kR);
  const Vec3 fn = hertz * (kKn * delta * Vec3(0, 0, -1) - kMass * p.gamma_n * Vec3(0, 0, 0.6));
  const Vec3 ft = -hertz * (kKt * vt * dt + kMass * p.gamma_t * vt);
  expect_vec_near(res.force, fn + ft, 1e-13 * fn.norm(), "force");
  expect_vec_near(h, vt * dt, 1e-25, "history");
  expect_vec_near(res.torque_i, -li * Vec3(0, 0, -1).cross(ft), 1e-12 * li * ft.norm(),
                  "torque_i");
  EXPECT_EQ(res.torque_j.norm(), 0.0);
}

// Head-on Hertz impact m_eff x'' = -k_n sqrt(R_eff) x^(3/2), x(0) = 0, x'(0) = v, by RK4 with
// a tiny step; returns the time at which x comes back to 0.
double rk4_contact_time(double kn, double r_eff, double m_eff, double v) {
  const double k = kn * std::sqrt(r_eff) / m_eff;
  auto acc = [k](double x) { return x > 0 ? -k * x * std::sqrt(x) : 0.0; };
  const double estimate = 3.2 * std::pow(m_eff * m_eff / (kn * kn * r_eff * v), 0.2);
  const double h = estimate / 50000;
  double t = 0, x = 0, u = v;
  for (;;) {
    const double k1x = u, k1u = acc(x);
    const double k2x = u + 0.5 * h * k1u, k2u = acc(x + 0.5 * h * k1x);
    const double k3x = u + 0.5 * h * k2u, k3u = acc(x + 0.5 * h * k2x);
    const double k4x = u + h * k3u, k4u = acc(x + h * k3x);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double un = u + h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u);
    if (xn < 0 && t > 0) return t + h * x / (x - xn);  // linear in the last step
    t += h, x = xn, u = un;
  }
}

TEST(HertzContact, ContactTimeAgainstRK4) {
  // The constant 3.218 is the closed form 2 (5/4)^(2/5) B(2/5, 1/2) / (5/2) = 3.21806...
  // rounded to four digits: allow 1e-4.
  for (double v : {0.3, 5.0, 40.0}) {
    for (auto [r_eff, m_eff] : {std::pair{kR / 2, kMass / 2}, std::pair{kR, kMass}}) {
      const double ref = rk4_contact_time(kKn, r_eff, m_eff, v);
      const double tc = HertzContact::contact_time(kKn, r_eff, m_eff, v);
      EXPECT_NEAR(tc / ref, 1.0, 1e-4) << "v = " << v << " m/s, R_eff = " << r_eff;
    }
  }
}

}  // namespace
}  // namespace magalign
