// Two-body reference values for DipoleDipole and FieldTorque (SPEC §3, paper eqs. 3-5 with
// the prefactor mu0/(4 pi) = 1e-7 T m/A): closed forms for the symmetric configurations,
// and for generic ones F = -grad U and torque = -dU/dtheta by central finite differences.
#include "dipole_dipole.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace magalign {
namespace {

constexpr double kD = 1e-6;
// |m| = sigma * mass for d = 1 um, rho = 7.5 g/cm^3, sigma = 148.6 A m^2/kg (SPEC §1).
const double kM = 148.6 * 7500.0 * std::numbers::pi / 6.0 * kD * kD * kD;

void expect_vec_near(const Vec3& a, const Vec3& b, double tol, const char* what) {
  EXPECT_LE((a - b).norm(), tol) << what << ": got " << a.transpose() << ", expected "
                                 << b.transpose();
}

TEST(DipoleDipole, HeadToTailAttracts) {
  const double r = 1.3 * kD;
  const Vec3 m(0, 0, kM);
  const auto res = DipoleDipole::evaluate(Vec3(0, 0, r), m, m);  // i above j, both along +z
  const double f = 6 * 1e-7 * kM * kM / std::pow(r, 4);
  expect_vec_near(res.force, Vec3(0, 0, -f), 1e-13 * f, "force on i (pulled down to j)");
  EXPECT_NEAR(res.energy, -2e-7 * kM * kM / std::pow(r, 3), 1e-13 * 2e-7 * kM * kM / std::pow(r, 3));
  EXPECT_EQ(res.torque_i.norm(), 0.0);
  EXPECT_EQ(res.torque_j.norm(), 0.0);
}

TEST(DipoleDipole, SideBySideParallelRepels) {
  const double r = kD;
  const Vec3 m(0, 0, kM);
  const auto res = DipoleDipole::evaluate(Vec3(r, 0, 0), m, m);
  const double f = 3 * 1e-7 * kM * kM / std::pow(r, 4);
  expect_vec_near(res.force, Vec3(f, 0, 0), 1e-13 * f, "force on i (pushed along +x)");
  const double u = 1e-7 * kM * kM / std::pow(r, 3);
  EXPECT_NEAR(res.energy, u, 1e-13 * u);
  EXPECT_LE(res.torque_i.norm(), 1e-13 * u);
  EXPECT_LE(res.torque_j.norm(), 1e-13 * u);
}

TEST(DipoleDipole, SideBySideAntiparallelAttracts) {
  const double r = 1.1 * kD;
  const auto res = DipoleDipole::evaluate(Vec3(0, r, 0), Vec3(0, 0, kM), Vec3(0, 0, -kM));
  const double f = 3 * 1e-7 * kM * kM / std::pow(r, 4);
  expect_vec_near(res.force, Vec3(0, -f, 0), 1e-13 * f, "force on i (pulled along -y)");
  const double u = 1e-7 * kM * kM / std::pow(r, 3);
  EXPECT_NEAR(res.energy, -u, 1e-13 * u);
  EXPECT_LE(res.torque_i.norm(), 1e-13 * u);
  EXPECT_LE(res.torque_j.norm(), 1e-13 * u);
}

TEST(DipoleDipole, OneMomentZeroGivesNothing) {
  const Vec3 r(0.3 * kD, -0.8 * kD, 0.7 * kD);
  const Vec3 m = kM * Vec3(0.2, 0.6, -0.3).normalized();
  for (bool zero_first : {false, true}) {
    const auto res = zero_first ? DipoleDipole::evaluate(r, Vec3::Zero(), m)
                                : DipoleDipole::evaluate(r, m, Vec3::Zero());
    EXPECT_EQ(res.force.norm(), 0.0);
    EXPECT_EQ(res.torque_i.norm(), 0.0);
    EXPECT_EQ(res.torque_j.norm(), 0.0);
    EXPECT_EQ(res.energy, 0.0);
  }
}

double energy(const Vec3& r, const Vec3& mi, const Vec3& mj) {
  return DipoleDipole::evaluate(r, mi, mj).energy;
}

// Generic pairs: the force is -grad_r U, the torques are -dU/dtheta of rotating one moment,
// and torque_i + torque_j + r x F = 0 (SPEC §3).
class DipoleOblique : public ::testing::TestWithParam<int> {};

TEST_P(DipoleOblique, ForceAndTorquesAreDerivativesOfTheEnergy) {
  const Vec3 configs[][3] = {
      {Vec3(0.9, 0.4, 0.6), Vec3(0.3, -0.5, 0.8), Vec3(-0.6, 0.2, 0.75)},
      {Vec3(-0.2, 1.1, 0.3), Vec3(1, 0.1, 0.05), Vec3(0.7, 0.7, -0.1)},
      {Vec3(0.1, 0.2, 2.2), Vec3(0.6, 0, 0.8), Vec3(-0.6, 0, 0.8)},
  };
  const auto& cfg = configs[GetParam()];
  const Vec3 r = cfg[0] * kD;
  const Vec3 mi = kM * cfg[1].normalized();
  const Vec3 mj = 0.7 * kM * cfg[2].normalized();  // unequal magnitudes
  const double rn = r.norm();
  const double f_scale = 1e-7 * kM * kM / std::pow(rn, 4);
  const double t_scale = 1e-7 * kM * kM / std::pow(rn, 3);
  const auto res = DipoleDipole::evaluate(r, mi, mj);
  ASSERT_GT(res.force.norm(), 0.1 * f_scale);
  ASSERT_GT(res.torque_i.norm(), 0.1 * t_scale);
  ASSERT_GT(res.torque_j.norm(), 0.1 * t_scale);

  // Central differences: truncation ~ (h/r)^2 ~ 1e-10 and round-off ~ 1e-16 / 1e-5 of the
  // scale; 1e-7 of the scale leaves room for both.
  const double h = 1e-5 * rn;
  Vec3 grad;
  for (int a = 0; a < 3; ++a) {
    Vec3 e = Vec3::Zero();
    e[a] = h;
    grad[a] = (energy(r + e, mi, mj) - energy(r - e, mi, mj)) / (2 * h);
  }
  expect_vec_near(res.force, -grad, 1e-7 * f_scale, "force vs -grad U");

  const double th = 1e-5;
  Vec3 dui, duj;
  for (int a = 0; a < 3; ++a) {
    const Eigen::AngleAxisd plus(th, Vec3::Unit(a)), minus(-th, Vec3::Unit(a));
    dui[a] = (energy(r, plus * mi, mj) - energy(r, minus * mi, mj)) / (2 * th);
    duj[a] = (energy(r, mi, plus * mj) - energy(r, mi, minus * mj)) / (2 * th);
  }
  expect_vec_near(res.torque_i, -dui, 1e-7 * t_scale, "torque_i vs -dU/dtheta_i");
  expect_vec_near(res.torque_j, -duj, 1e-7 * t_scale, "torque_j vs -dU/dtheta_j");

  const Vec3 sum = res.torque_i + res.torque_j + r.cross(res.force);
  EXPECT_LE(sum.norm(), 1e-13 * t_scale) << sum.transpose();
  // ... and the torques are not simply opposite.
  EXPECT_GT((res.torque_i + res.torque_j).norm(), 0.01 * t_scale);

  // The energy itself, written out: U = mu0/(4 pi r^3) [m_i.m_j - 3 (m_i.r^)(m_j.r^)].
  const Vec3 rh = r / rn;
  const double u = 1e-7 / std::pow(rn, 3) * (mi.dot(mj) - 3 * mi.dot(rh) * mj.dot(rh));
  EXPECT_NEAR(res.energy, u, 1e-13 * t_scale);
}

INSTANTIATE_TEST_SUITE_P(Pairs, DipoleOblique, ::testing::Values(0, 1, 2));

TEST(FieldTorque, TorqueAndZeemanEnergy) {
  const Vec3 m(1e-13, 2e-13, 3e-13);
  const Vec3 B(0, 0, 1.4);
  const auto res = FieldTorque::evaluate(m, B);
  // m x B = (m_y B_z, -m_x B_z, 0); -m.B = -m_z B_z.
  expect_vec_near(res.torque, Vec3(2.8e-13, -1.4e-13, 0), 1e-27, "torque");
  EXPECT_NEAR(res.energy, -4.2e-13, 1e-27);

  const Vec3 B2(0.3, -0.5, 0.2);
  const auto res2 = FieldTorque::evaluate(m, B2);
  // Rotating m by +theta about axis a changes -m.B by -(e_a x m).B: torque_a = (e_a x m).B.
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(res2.torque[a], Vec3::Unit(a).cross(m).dot(B2), 1e-27) << "axis " << a;
  EXPECT_NEAR(res2.energy, -(0.3e-13 - 1e-13 + 0.6e-13), 1e-27);
}

}  // namespace
}  // namespace magalign
