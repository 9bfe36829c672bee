// Verlet neighbour list built on a cell grid (half list: each pair once, i < j, never two
// spheres of one body). Rebuilt only when a sphere has moved more than half the skin since
// the last build; tangential contact history rides along with the pair across rebuilds.
#pragma once

#include <cstdint>
#include <vector>

#include "thread_team.hpp"
#include "vec.hpp"

namespace magalign {

struct NeighbourList {
  bool keeps_history = true;       // contact lists keep springs; the dipole list does not
  std::vector<int> start;          // (n_spheres + 1) CSR offsets into j
  std::vector<int> j;              // (n_pairs) partner of the owning sphere i, j > i
  std::vector<Vec3> history;       // (n_pairs x 3) tangential spring of the contact, m (empty without)
  std::vector<std::uint8_t> touching;  // (n_pairs) 1 while the pair is in contact (empty without)
  // (n_pairs x 3) rolling spring of the contact, m (rolling resistance; else empty); it rides
  // along with the tangential one.
  bool keeps_rolling = false;
  std::vector<Vec3> rolling;
  std::vector<Vec3> x_ref;         // (n_spheres x 3) positions at the last build
  double cutoff = 0;               // interaction range + skin
  long builds = 0;

  int n_pairs() const { return static_cast<int>(j.size()); }
};

// Rebuilds `list` for positions x (n spheres) inside the box [lo, hi] (spheres slightly
// outside are binned at the edge), keeping history for pairs that were touching. The rows
// are built in blocks (row_start: (blocks + 1) first rows, 0 ... n) on the team's threads;
// the list does not depend on either.
void build_neighbours(NeighbourList& list, const Vec3* x, int n, const std::vector<int>& body,
                      double cutoff, const Vec3& lo, const Vec3& hi, ThreadTeam& team,
                      const std::vector<int>& row_start);
// The same on this thread, in one block.
void build_neighbours(NeighbourList& list, const Vec3* x, int n, const std::vector<int>& body,
                      double cutoff, const Vec3& lo, const Vec3& hi);

// Renumbers the spheres (new_index[old] = new), keeping only the touching pairs with their
// history; build_neighbours then carries them into a full list.
void renumber_touching(NeighbourList& list, const std::vector<int>& new_index);

// Largest squared displacement of any sphere since the last build.
double max_displacement2(const NeighbourList& list, const Vec3* x, int n);

}  // namespace magalign
