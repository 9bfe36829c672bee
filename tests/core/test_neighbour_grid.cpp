// The Verlet list on a cell grid against brute force over all pairs.
#include "neighbour_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <utility>
#include <vector>

namespace magalign {
namespace {

constexpr double kD = 1e-6;

using PairSet = std::set<std::pair<int, int>>;

struct Box {
  Vec3 lo, hi;
};

// The extents the engine passes: [0, side]^2 x [0, lid].
const Box kBox{Vec3::Zero(), Vec3(10 * kD, 10 * kD, 8 * kD)};

double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1p-53; }

// n random positions in the box, a few of them up to half a diameter outside it (the engine
// tolerates a diameter of slack before it calls a blow-up).
std::vector<Vec3> random_positions(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Vec3> x(n);
  const Vec3 ext = kBox.hi - kBox.lo;
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) x[i][a] = kBox.lo[a] + uniform(rng) * ext[a];
  for (int i = 0; i < n; i += 37) x[i][i % 3] = -0.5 * kD * uniform(rng);
  for (int i = 11; i < n; i += 41) x[i][i % 3] = kBox.hi[i % 3] + 0.5 * kD * uniform(rng);
  return x;
}

std::vector<int> own_bodies(int n) {
  std::vector<int> b(n);
  for (int i = 0; i < n; ++i) b[i] = i;
  return b;
}

PairSet brute_force(const std::vector<Vec3>& x, const std::vector<int>& body, double cutoff) {
  PairSet s;
  for (int i = 0; i < static_cast<int>(x.size()); ++i)
    for (int j = i + 1; j < static_cast<int>(x.size()); ++j)
      if (body[i] != body[j] && (x[i] - x[j]).norm() < cutoff) s.insert({i, j});
  return s;
}

// The list as a set of pairs, checking its CSR layout on the way.
PairSet listed(const NeighbourList& nl, int n) {
  PairSet s;
  EXPECT_EQ(static_cast<int>(nl.start.size()), n + 1);
  EXPECT_EQ(nl.start.front(), 0);
  EXPECT_EQ(nl.start.back(), nl.n_pairs());
  EXPECT_EQ(nl.history.size(), nl.j.size());
  EXPECT_EQ(nl.touching.size(), nl.j.size());
  for (int i = 0; i < n; ++i)
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      EXPECT_GT(nl.j[k], i);
      EXPECT_TRUE(s.insert({i, nl.j[k]}).second) << "pair listed twice: " << i << " " << nl.j[k];
    }
  return s;
}

class NeighbourCutoff : public ::testing::TestWithParam<double> {};

TEST_P(NeighbourCutoff, ListEqualsBruteForcePairs) {
  const int n = 400;
  const double cutoff = GetParam() * kD;
  const auto x = random_positions(n, 7);
  const auto body = own_bodies(n);
  NeighbourList nl;
  build_neighbours(nl, x.data(), n, body, cutoff, kBox.lo, kBox.hi);
  const PairSet expected = brute_force(x, body, cutoff);
  ASSERT_GT(expected.size(), 100u);
  EXPECT_EQ(listed(nl, n), expected);
  EXPECT_EQ(nl.cutoff, cutoff);
  for (int k = 0; k < nl.n_pairs(); ++k) {
    EXPECT_EQ(nl.history[k].norm(), 0.0);
    EXPECT_EQ(nl.touching[k], 0);
  }
}

// Contact range + skin; the default dipole cutoff 2.5 d + skin; wider than the box (one cell).
INSTANTIATE_TEST_SUITE_P(Cutoffs, NeighbourCutoff, ::testing::Values(1.1, 2.6, 12.0));

// A denser bed, numbered at random and then in space (along x): as the range grows the
// search's cells reach one (0.6 and 1.1 d), two (2.6 d) and three (3.2 d) cells out, and a
// row's partners are put in order by a bitmap when their numbers are close (the spatial
// numbering) and by sorting when not. Row by row against brute force, without a set of all
// pairs (the sanitized build keeps what a test allocated, and a later test forks).
TEST(NeighbourGrid, ListEqualsBruteForceInAnyNumbering) {
  const int n = 2000;
  auto x = random_positions(n, 31);
  const auto body = own_bodies(n);
  for (bool spatial : {false, true}) {
    if (spatial) std::sort(x.begin(), x.end(), [](const Vec3& a, const Vec3& b) { return a.x() < b.x(); });
    for (double cutoff : {0.6 * kD, 1.1 * kD, 2.6 * kD, 3.2 * kD}) {
      NeighbourList nl;
      build_neighbours(nl, x.data(), n, body, cutoff, kBox.lo, kBox.hi);
      ASSERT_EQ(static_cast<int>(nl.start.size()), n + 1);
      long pairs = 0;
      std::vector<int> expected;
      for (int i = 0; i < n; ++i) {
        expected.clear();
        for (int j = i + 1; j < n; ++j)
          if ((x[i] - x[j]).squaredNorm() < cutoff * cutoff) expected.push_back(j);
        const std::vector<int> row(nl.j.begin() + nl.start[i], nl.j.begin() + nl.start[i + 1]);
        ASSERT_EQ(row, expected) << "sphere " << i << ", cutoff " << cutoff / kD << " d, spatial " << spatial;
        pairs += static_cast<long>(expected.size());
      }
      EXPECT_GT(pairs, 1000);
    }
  }
}

TEST(NeighbourGrid, PairsWithinCutoffMinusSkinStayListedAfterSmallMoves) {
  const int n = 400;
  const double skin = 0.1 * kD, cutoff = 1.0 * kD + skin;
  auto x = random_positions(n, 11);
  const auto body = own_bodies(n);
  NeighbourList nl;
  build_neighbours(nl, x.data(), n, body, cutoff, kBox.lo, kBox.hi);
  const PairSet list = listed(nl, n);

  std::mt19937_64 rng(12);
  double max_d2 = 0;
  for (auto& p : x) {
    Vec3 dir(uniform(rng) - 0.5, uniform(rng) - 0.5, uniform(rng) - 0.5);
    const Vec3 step = dir.normalized() * (0.4999 * skin * std::sqrt(uniform(rng)));
    p += step;
    max_d2 = std::max(max_d2, step.squaredNorm());
  }
  EXPECT_NEAR(max_displacement2(nl, x.data(), n), max_d2, 1e-12 * max_d2);
  EXPECT_LE(max_displacement2(nl, x.data(), n), 0.25 * skin * skin);

  const PairSet close = brute_force(x, body, cutoff - skin);
  ASSERT_GT(close.size(), 100u);
  for (const auto& pr : close)
    EXPECT_TRUE(list.count(pr)) << "pair " << pr.first << "-" << pr.second << " lost";
}

TEST(NeighbourGrid, SpheresOfOneBodyAreNeverListed) {
  // Clumps of three spheres each, the spheres of a clump 0.6 d apart.
  const int n_bodies = 120, n = 3 * n_bodies;
  const auto centres = random_positions(n_bodies, 5);
  std::vector<Vec3> x;
  std::vector<int> body;
  for (int b = 0; b < n_bodies; ++b)
    for (int s = 0; s < 3; ++s) {
      x.push_back(centres[b] + 0.6 * kD * Vec3::Unit(s));
      body.push_back(b);
    }
  const double cutoff = 1.1 * kD;
  NeighbourList nl;
  build_neighbours(nl, x.data(), n, body, cutoff, kBox.lo, kBox.hi);
  const PairSet got = listed(nl, n);
  for (const auto& [i, j] : got) EXPECT_NE(body[i], body[j]) << i << " " << j;
  const PairSet expected = brute_force(x, body, cutoff);
  EXPECT_EQ(got, expected);
  // The exclusion matters here: every clump has its own pairs within the cutoff.
  EXPECT_EQ(brute_force(x, own_bodies(n), cutoff).size(), expected.size() + 3u * n_bodies);
}

TEST(NeighbourGrid, TouchingPairsKeepTheirHistoryAcrossARebuild) {
  const int n = 400;
  const double cutoff = 1.1 * kD;
  auto x = random_positions(n, 21);
  const auto body = own_bodies(n);
  NeighbourList nl;
  build_neighbours(nl, x.data(), n, body, cutoff, kBox.lo, kBox.hi);
  ASSERT_GT(nl.n_pairs(), 100);

  // Every third pair is a contact with a history that names it; the others carry a stale
  // history that must not survive.
  auto tag = [](int i, int j) { return Vec3(i * 1e-12, j * 1e-12, (i + j) * 1e-13); };
  std::set<std::pair<int, int>> touching;
  for (int i = 0; i < n; ++i)
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const int j = nl.j[k];
      if (k % 3 == 0) {
        nl.touching[k] = 1;
        nl.history[k] = tag(i, j);
        touching.insert({i, j});
      } else {
        nl.history[k] = Vec3(1, 1, 1);
      }
    }
  // Move everything a little (cells change, partners get added and lost), then rebuild.
  std::mt19937_64 rng(22);
  for (auto& p : x) p += 0.3 * kD * Vec3(uniform(rng) - 0.5, uniform(rng) - 0.5, uniform(rng) - 0.5);
  build_neighbours(nl, x.data(), n, body, cutoff, kBox.lo, kBox.hi);
  EXPECT_EQ(listed(nl, n), brute_force(x, body, cutoff));
  EXPECT_EQ(nl.builds, 2);

  int kept = 0;
  for (int i = 0; i < n; ++i)
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const int j = nl.j[k];
      if (touching.count({i, j})) {
        ++kept;
        EXPECT_EQ(nl.touching[k], 1) << i << " " << j;
        EXPECT_EQ(nl.history[k], tag(i, j)) << i << " " << j;
      } else {
        EXPECT_EQ(nl.touching[k], 0) << i << " " << j;
        EXPECT_EQ(nl.history[k].norm(), 0.0) << i << " " << j;
      }
    }
  EXPECT_GT(kept, 20);
  EXPECT_LT(kept, static_cast<int>(touching.size()));  // some contacts moved out of range
}

}  // namespace
}  // namespace magalign
