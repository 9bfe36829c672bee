// The mean field beyond the dipole cutoff (core/mean_field.hpp; docs/model.md, Mean field
// beyond the cutoff): the prism's demagnetising factors against their limits, the Lorentz
// field against a brute-force lattice sum, and the engine's torque as -dE/dpsi.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "engine.hpp"
#include "free_spheres.hpp"
#include "magnetization.hpp"
#include "mean_field.hpp"
#include "model.hpp"

namespace magalign {
namespace {

constexpr double kD = 1e-6;

TEST(PrismDemag, CubeIsOneThirdEach) {
  const Vec3 n = prism_demag_factors(2.0, 2.0, 2.0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(n[k], 1.0 / 3.0, 1e-14);
}

TEST(PrismDemag, FactorsSumToOne) {
  for (const Vec3& l : {Vec3(1, 2, 3), Vec3(6, 6, 9.6), Vec3(10, 10, 9.9), Vec3(0.3, 5, 1), Vec3(7, 0.2, 0.02)}) {
    const Vec3 n = prism_demag_factors(l.x(), l.y(), l.z());
    EXPECT_NEAR(n.sum(), 1.0, 1e-12) << l.transpose();
    for (int k = 0; k < 3; ++k) EXPECT_GT(n[k], 0);
    // The longest side has the smallest factor.
    int longest;
    l.maxCoeff(&longest);
    EXPECT_EQ(n.minCoeff(), n[longest]) << l.transpose();
  }
  // Scale-free.
  const Vec3 a = prism_demag_factors(1, 2, 3), b = prism_demag_factors(1e-6, 2e-6, 3e-6);
  EXPECT_NEAR((a - b).norm(), 0, 1e-12);
}

// A thin plate magnetised across has N_z -> 1, a long rod along its axis N_z -> 0 (and a
// square rod N_x = N_y -> 1/2 across it).
TEST(PrismDemag, ThinPlateAndLongRodLimits) {
  const Vec3 plate = prism_demag_factors(1, 1, 1e-4);
  EXPECT_GT(plate.z(), 0.999);
  EXPECT_LT(plate.x(), 5e-4);
  const Vec3 rod = prism_demag_factors(1, 1, 1e4);
  EXPECT_LT(rod.z(), 1e-4);
  EXPECT_NEAR(rod.x(), 0.5, 1e-4);
  EXPECT_NEAR(rod.y(), 0.5, 1e-4);
  // Between: monotonic in the aspect ratio.
  double last = 1;
  for (double h : {0.01, 0.1, 0.5, 1.0, 2.0, 10.0, 100.0}) {
    const double nz = prism_demag_factors(1, 1, h).z();
    EXPECT_LT(nz, last) << h;
    last = nz;
  }
}

// Equal parallel dipoles m on a simple-cubic lattice of spacing a filling an nx x ny x nz
// prism: M = m / a^3. What the mean field stands for, by brute force, in units of mu0 M
// along m.
struct LatticeFields {
  double all_pairs;   // the field of all other dipoles, averaged over every site
  double beyond_rc;   // of the dipoles beyond rc only, averaged over every site
  double beyond_rc_inner, all_pairs_inner;  // both averaged over the sites whose rc sphere lies inside
  int inner = 0;
};

LatticeFields lattice_fields(int nx, int ny, int nz, double rc, const Vec3& m) {
  std::vector<Vec3> site;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) site.emplace_back(i + 0.5, j + 0.5, k + 0.5);
  const Vec3 box(nx, ny, nz);
  const double mu0_m = kMu0 * m.norm();  // mu0 M with a = 1, M = |m|
  const Vec3 mhat = m.normalized();
  LatticeFields out{0, 0, 0, 0, 0};
  for (size_t i = 0; i < site.size(); ++i) {
    Vec3 all = Vec3::Zero(), far = Vec3::Zero();
    for (size_t j = 0; j < site.size(); ++j) {
      if (i == j) continue;
      const Vec3 r = site[i] - site[j];
      const Vec3 b = dipole_field(r, m);
      all += b;
      if (r.squaredNorm() > rc * rc) far += b;
    }
    out.all_pairs += all.dot(mhat) / mu0_m;
    out.beyond_rc += far.dot(mhat) / mu0_m;
    if ((site[i].array() > rc).all() && ((box - site[i]).array() > rc).all()) {
      out.beyond_rc_inner += far.dot(mhat) / mu0_m;
      out.all_pairs_inner += all.dot(mhat) / mu0_m;
      ++out.inner;
    }
  }
  out.all_pairs /= site.size(), out.beyond_rc /= site.size();
  if (out.inner) out.beyond_rc_inner /= out.inner, out.all_pairs_inner /= out.inner;
  return out;
}

// The Lorentz field mu0 (1/3 - N) M is the dipolar field of the whole bed averaged over its
// sites (N being magnetometric, a volume average): within a few % for a column magnetised
// along and across, and a slab; 0 for a cube. Beyond rc the explicit pair sum inside the
// cavity leaves the rest: at sites whose cavity is whole, the far field is the whole field
// (on a cubic lattice the sum over a whole sphere vanishes); near the walls the cavity is cut
// and the far field there falls short of the Lorentz field (docs/model.md gives the sizes).
TEST(MeanFieldLattice, LorentzFieldIsTheAveragedDipolarFieldOfTheBox) {
  struct Case {
    int nx, ny, nz;
    Vec3 m;
  };
  for (const Case& c : {Case{12, 12, 24, Vec3::UnitZ()}, Case{12, 12, 24, Vec3::UnitX()},
                        Case{24, 24, 6, Vec3::UnitZ()}, Case{10, 10, 10, Vec3::UnitZ()}}) {
    const double rc = 2.5;
    const LatticeFields f = lattice_fields(c.nx, c.ny, c.nz, rc, 1e-13 * c.m);
    const Vec3 n = prism_demag_factors(c.nx, c.ny, c.nz);
    const double lorentz = (Vec3::Constant(1.0 / 3.0) - n).dot(c.m);
    const double scale = 1.0 / 3.0;
    std::printf("%2d x %2d x %2d, m along %s: Lorentz %+.4f, all pairs %+.4f; beyond 2.5: all sites %+.4f, "
                "%d inner sites %+.4f (mu0 M)\n",
                c.nx, c.ny, c.nz, c.m.x() > 0 ? "x" : "z", lorentz, f.all_pairs, f.beyond_rc, f.inner,
                f.beyond_rc_inner);
    EXPECT_NEAR(f.all_pairs, lorentz, 0.03 * std::max(std::abs(lorentz), 0.1 * scale)) << c.nx << c.ny << c.nz;
    if (f.inner) {
      EXPECT_NEAR(f.beyond_rc_inner, f.all_pairs_inner, 1e-9 * scale);
    }
    if (std::abs(lorentz) > 0.01) {
      const double ratio = f.beyond_rc / lorentz;
      EXPECT_GT(ratio, 0.6);
      EXPECT_LT(ratio, 0.95);
    }
  }
}

// Five spheres, some within the cutoff of each other and some beyond, in the mean field of a
// column 2 x 2 x 6 d (strong: its prism holds few moments): the dipole torque on each body is
// -dE/dpsi of the dipolar energy (pairs and E_mf) about any axis, and the mean field adds
// exactly m_i x B_mf to it.
TEST(MeanFieldEngine, TorqueIsMinusTheEnergyGradient) {
  Model m = free_model(5);
  m.dipole_cutoff = 2.5 * kD;
  m.mean_field = true;
  set_mean_field_bed(m, 6 * kD);
  m.mean_field_box = BoxMeanField::of_prism(2 * kD, 2 * kD, 6 * kD);
  Model off = m;
  off.mean_field = false;
  const Vec3 c = Vec3::Constant(kFreeBox / 2);
  const std::vector<Vec3> x = {c, c + Vec3(1.1, 0.2, 0.1) * kD, c + Vec3(-0.3, 1.3, 0.9) * kD,
                               c + Vec3(2.6, -0.4, 1.0) * kD, c + Vec3(0.2, 0.1, 3.4) * kD};
  std::vector<Quat> q;  // easy axes (+z in the body) tilted from +z by 0.2 to 1 rad, about several axes
  for (int b = 0; b < 5; ++b) q.emplace_back(Eigen::AngleAxisd(0.2 * (b + 1), Vec3(1, 0.5 * b - 1, 0.3).normalized()));
  auto run = [&](const Model& model, int body, const Vec3& axis, double psi, Vec3* torque) {
    std::vector<Quat> turned = q;
    turned[body] = Quat(Eigen::AngleAxisd(psi, axis)) * q[body];
    Engine e(model, state_at_rest(model, x, turned), true, false);
    StageTimes times;
    EXPECT_EQ(e.compute_forces(1e-12, times), "");
    if (torque) *torque = e.state().tau_slow[body];
    return e.state().stats.e_dipolar;
  };
  Engine probe(m, state_at_rest(m, x, q), true, false);
  Vec3 sum = Vec3::Zero();
  for (const Vec3& mi : probe.state().ms) sum += mi;
  const Vec3 b_mf = BoxMeanField::field(m.mean_field_box, sum);
  const double m_s = m.sphere_moment[0];
  std::printf("B_mf = (%.4f, %.4f, %.4f) T\n", b_mf.x(), b_mf.y(), b_mf.z());
  ASSERT_GT(b_mf.norm(), 0.005) << "a weak mean field makes a weak test";
  for (int body : {0, 3}) {
    for (const Vec3& axis : {Vec3(Vec3::UnitX()), Vec3(Vec3(1, -2, 0.5).normalized())}) {
      Vec3 torque, torque_off;
      run(m, body, axis, 0, &torque);
      run(off, body, axis, 0, &torque_off);
      const double h = 1e-5;
      const double de = (run(m, body, axis, h, nullptr) - run(m, body, axis, -h, nullptr)) / (2 * h);
      EXPECT_NEAR(torque.dot(axis), -de, 1e-6 * m_s * b_mf.norm()) << body;
      const Vec3 extra = probe.state().ms[body].cross(b_mf);
      EXPECT_NEAR((torque - torque_off - extra).norm(), 0, 1e-9 * m_s * b_mf.norm()) << body;
    }
  }
  // The energy: the pairs' and -1/2 S . B_mf.
  const double e_on = run(m, 0, Vec3::UnitX(), 0, nullptr), e_off = run(off, 0, Vec3::UnitX(), 0, nullptr);
  EXPECT_NEAR(e_on - e_off, BoxMeanField::energy(m.mean_field_box, sum), 1e-12 * m_s * b_mf.norm());
}

}  // namespace
}  // namespace magalign
