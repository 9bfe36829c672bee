// The force loops on their own, with toy evaluators: every listed pair that interacts once,
// Newton's third law, the torques on both sides, the energies, batches longer than one
// flush, the partner's vector gathered for the evaluator; the one-body loop only where the
// evaluator acts.
#include "pair_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace magalign {
namespace {

// A linear spring between spheres closer than `range`, a torque k (r x q_j) on i and
// -k (r x q_i) on j, energy k r^2 / 2; counts what it was shown.
struct SpringPairs {
  double k, range;
  const Vec3* partner_vector;
  int asked = 0, evaluated = 0;

  bool interacts(int, int, int, double r2) {
    ++asked;
    return r2 < range * range;
  }
  void evaluate(PairBatch& b) {
    for (int p = 0; p < b.n; ++p) {
      const Vec3 r(b.rx[p], b.ry[p], b.rz[p]);
      const Vec3 qi(b.px[p], b.py[p], b.pz[p]), qj(b.qx[p], b.qy[p], b.qz[p]);
      b.set(p, -k * r, k * r.cross(qj), -k * r.cross(qi), 0.5 * k * b.r2[p]);
      ++evaluated;
    }
  }
};

// All pairs i < j of n spheres as a half list.
NeighbourList all_pairs(int n) {
  NeighbourList l;
  l.start.push_back(0);
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) l.j.push_back(j);
    l.start.push_back(static_cast<int>(l.j.size()));
  }
  return l;
}

// 150 spheres on a curve about 1 apart: with a range of 100, sphere 0 has 149 listed
// partners (more than two batches); with a range of 3, rows of a few pairs, so that a batch
// holds many rows.
class PairLoopRange : public ::testing::TestWithParam<double> {};

TEST_P(PairLoopRange, EveryInteractingPairOnceWithNewtonsThirdLawInListOrder) {
  const int n = 150;
  const double range = GetParam();
  std::vector<Vec3> x(n), q(n);
  for (int i = 0; i < n; ++i) x[i] = Vec3(i, 0.001 * i * i, 0), q[i] = Vec3(0, 0, 1 + i);
  const NeighbourList list = all_pairs(n);
  SpringPairs pair{2.0, range, q.data()};
  std::vector<Vec3> f(n, Vec3::Zero()), t(n, Vec3::Zero());
  double energy = 0;
  const std::vector<int> at(list.j.begin(), list.j.end());  // sums of all spheres from 0
  pair_loop(list, x.data(), 0, n, pair, f.data(), t.data(), at.data(), energy);

  // The same sums pair by pair in the loop's promised order: each pair's share to its partner
  // in list order, the owner's own sum (of its row, in order) once its row is done.
  std::vector<Vec3> fw(n, Vec3::Zero()), tw(n, Vec3::Zero());
  double ew = 0;
  int within = 0;
  for (int i = 0; i < n; ++i) {
    Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
    for (int j = i + 1; j < n; ++j) {
      const Vec3 r = x[i] - x[j];
      if (r.squaredNorm() >= range * range) continue;
      ++within;
      const Vec3 force = -2 * r;
      fi += force, fw[j] -= force;
      ti += 2 * r.cross(q[j]), tw[j] += -2 * r.cross(q[i]);
      ew += 0.5 * 2 * r.squaredNorm();
    }
    fw[i] += fi, tw[i] += ti;
  }
  EXPECT_EQ(pair.asked, n * (n - 1) / 2);
  EXPECT_EQ(pair.evaluated, within);
  ASSERT_GT(within, 200);
  ASSERT_LT(within, n * (n - 1) / 2);  // the range left some listed pairs out
  Vec3 total = Vec3::Zero();
  for (int i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(f[i][a], fw[i][a]) << "force on " << i;
      EXPECT_EQ(t[i][a], tw[i][a]) << "torque on " << i;
    }
    total += f[i];
  }
  EXPECT_LE(total.norm(), 1e-9);
  EXPECT_EQ(energy, ew);
}

INSTANTIATE_TEST_SUITE_P(Ranges, PairLoopRange, ::testing::Values(100.0, 3.0));

// Spheres below z = 1 get a push; the rest are never handed to evaluate.
struct FloorPush {
  const Vec3* x;
  int evaluated = 0;
  bool acts_on(int i) const { return x[i].z() < 1; }
  void evaluate(int i, Vec3& f, Vec3&, double& energy) {
    ++evaluated;
    f += Vec3(0, 0, 1 - x[i].z());
    energy += 1;
  }
};

TEST(OneBodyLoop, OnlyWhereTheEvaluatorActs) {
  const int n = 200;  // more than one batch of the loop
  std::vector<Vec3> x(n), f(n, Vec3::Zero()), t(n, Vec3::Zero());
  for (int i = 0; i < n; ++i) x[i] = Vec3(0, 0, (i % 7) * 0.3);
  FloorPush push{x.data()};
  double energy = 0;
  one_body_loop(0, n, push, f.data(), t.data(), energy);
  int below = 0;
  for (int i = 0; i < n; ++i) {
    const bool acts = x[i].z() < 1;
    below += acts;
    EXPECT_EQ(f[i], acts ? Vec3(0, 0, 1 - x[i].z()) : Vec3::Zero()) << i;
  }
  EXPECT_EQ(push.evaluated, below);
  EXPECT_EQ(energy, below);
}

}  // namespace
}  // namespace magalign
