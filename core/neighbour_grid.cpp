#include "neighbour_grid.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <utility>
#include <cmath>

namespace magalign {

void build_neighbours(NeighbourList& list, const Vec3* x, int n, const std::vector<int>& body,
                      double cutoff, const Vec3& lo, const Vec3& hi) {
  ThreadTeam one;
  build_neighbours(list, x, n, body, cutoff, lo, hi, one, {0, n});
}

void build_neighbours(NeighbourList& list, const Vec3* x, int n, const std::vector<int>& body,
                      double cutoff, const Vec3& lo, const Vec3& hi, ThreadTeam& team,
                      const std::vector<int>& row_start) {
  // Cells at least cutoff / reach wide, so that all partners are within `reach` cells in
  // each direction. A sparse box would need far more cells than spheres: the cells are at
  // least so wide that there are at most about two per sphere. Of reach 1, 2 and 3 the one
  // that visits the fewest cells and spheres (a visit to a cell counted as one sphere): a
  // dipole range of 2.6 d in a bed of 10 d is one cell of the whole bed at reach 1. The list
  // is the same whatever the grid, only the search differs.
  double extent[3], volume = 1;
  for (int a = 0; a < 3; ++a) extent[a] = std::max(hi[a] - lo[a], cutoff), volume *= extent[a];
  const double min_cell = std::cbrt(volume / std::max(2.0 * n, 27.0));
  int reach = 1;
  double cell = std::max(cutoff, min_cell), best = INFINITY;
  for (int r = 1; r <= 3; ++r) {
    const double width = std::max(cutoff / r, min_cell), side = 2 * r + 1;
    const double cost = side * side * side * (1 + n * width * width * width / volume);
    if (cost < best) best = cost, reach = r, cell = width;
  }
  int dims[3];
  double inv_cell[3];
  for (int a = 0; a < 3; ++a) {
    dims[a] = std::max(1, static_cast<int>(extent[a] / cell));
    inv_cell[a] = dims[a] / extent[a];
  }
  const long n_cells = static_cast<long>(dims[0]) * dims[1] * dims[2];
  std::vector<int> cell_of(n);
  std::vector<int> cell_start(n_cells + 1, 0);
  auto coord = [&](const Vec3& p, int a) {
    return std::clamp(static_cast<int>((p[a] - lo[a]) * inv_cell[a]), 0, dims[a] - 1);
  };
  for (int i = 0; i < n; ++i) {
    const int c = (coord(x[i], 2) * dims[1] + coord(x[i], 1)) * dims[0] + coord(x[i], 0);
    cell_of[i] = c;
    ++cell_start[c + 1];
  }
  for (long c = 0; c < n_cells; ++c) cell_start[c + 1] += cell_start[c];
  // The spheres cell by cell, with their positions and bodies beside them (the search reads
  // them in that order).
  std::vector<int> cell_items(n), cell_body(n);
  std::vector<Vec3> cell_x(n);
  {
    std::vector<int> fill(cell_start.begin(), cell_start.end() - 1);
    for (int i = 0; i < n; ++i) {
      const int k = fill[cell_of[i]]++;
      cell_items[k] = i, cell_body[k] = body[i], cell_x[k] = x[i];
    }
  }

  // Touching pairs of the old list, per owner, to carry their history over.
  NeighbourList old;
  std::swap(old.start, list.start);
  std::swap(old.j, list.j);
  std::swap(old.history, list.history);
  std::swap(old.touching, list.touching);
  std::swap(old.rolling, list.rolling);
  const bool have_old = static_cast<int>(old.start.size()) == n + 1;

  // Each block's rows into a list of its own, then the blocks one after another.
  const int blocks = static_cast<int>(row_start.size()) - 1;
  std::vector<std::vector<int>> partners(blocks);
  list.start.assign(n + 1, 0);
  const double rc2 = cutoff * cutoff;
  team.run(blocks, [&](int blk) {
    std::vector<int>& js = partners[blk];
    // A row's candidates, written whether or not they are partners and counted only if they
    // are: no branch that the pairs' order makes unpredictable.
    std::vector<int> row_partners(n);
    std::vector<std::uint64_t> seen(n / 64 + 1, 0);  // a bitmap of the row's partners, zero between rows
    const int* items = cell_items.data();
    const int* item_body = cell_body.data();
    const Vec3* item_x = cell_x.data();
    for (int i = row_start[blk]; i < row_start[blk + 1]; ++i) {
      const int cx = coord(x[i], 0), cy = coord(x[i], 1), cz = coord(x[i], 2);
      const Vec3 xi = x[i];
      const int bi = body[i];
      const int x0 = std::max(cx - reach, 0), x1 = std::min(cx + reach, dims[0] - 1);
      int count = 0;
      for (int z = std::max(cz - reach, 0); z <= std::min(cz + reach, dims[2] - 1); ++z)
        for (int y = std::max(cy - reach, 0); y <= std::min(cy + reach, dims[1] - 1); ++y) {
          // The cells x0 ... x1 of a row are consecutive.
          const int row = (z * dims[1] + y) * dims[0];
          for (int k = cell_start[row + x0]; k < cell_start[row + x1 + 1]; ++k) {
            const int jj = items[k];
            row_partners[count] = jj;
            count += (jj > i) & (item_body[k] != bi) & ((xi - item_x[k]).squaredNorm() < rc2);
          }
        }
      // Ascending partners: a cache-friendly order that does not depend on the grid. Partners
      // close in number (a bed in spatial order) are put in order by a bitmap of their
      // numbers, others by sorting.
      int lo_j = n, hi_j = -1;
      for (int c = 0; c < count; ++c) lo_j = std::min(lo_j, row_partners[c]), hi_j = std::max(hi_j, row_partners[c]);
      if (count > 0 && hi_j - lo_j < 256 * count) {
        for (int c = 0; c < count; ++c) seen[row_partners[c] >> 6] |= std::uint64_t{1} << (row_partners[c] & 63);
        for (int word = lo_j >> 6; word <= hi_j >> 6; ++word)
          for (std::uint64_t bits = std::exchange(seen[word], 0); bits; bits &= bits - 1)
            js.push_back(word * 64 + std::countr_zero(bits));
      } else {
        std::sort(row_partners.begin(), row_partners.begin() + count);
        js.insert(js.end(), row_partners.begin(), row_partners.begin() + count);
      }
      list.start[i + 1] = count;
    }
  });
  for (int i = 0; i < n; ++i) list.start[i + 1] += list.start[i];
  list.j.resize(list.start[n]);
  const bool carry = have_old && list.keeps_history && old.touching.size() == old.j.size();
  if (list.keeps_history) {
    list.history.assign(list.j.size(), Vec3::Zero());
    list.touching.assign(list.j.size(), 0);
  } else {
    list.history.clear(), list.touching.clear();
  }
  const bool rolling = list.keeps_history && list.keeps_rolling;
  const bool carry_rolling = carry && old.rolling.size() == old.j.size();
  if (rolling) list.rolling.assign(list.j.size(), Vec3::Zero());
  team.run(blocks, [&](int blk) {
    std::copy(partners[blk].begin(), partners[blk].end(), list.j.begin() + list.start[row_start[blk]]);
    if (!carry) return;
    for (int i = row_start[blk]; i < row_start[blk + 1]; ++i) {
      int k = list.start[i];
      const int k_end = list.start[i + 1];
      for (int o = old.start[i]; o < old.start[i + 1]; ++o) {
        if (!old.touching[o]) continue;
        // Both segments are sorted by partner: advance to it.
        while (k < k_end && list.j[k] < old.j[o]) ++k;
        if (k < k_end && list.j[k] == old.j[o]) {
          list.history[k] = old.history[o];
          list.touching[k] = 1;
          if (rolling && carry_rolling) list.rolling[k] = old.rolling[o];
        }
      }
    }
  });
  list.x_ref.assign(x, x + n);
  list.cutoff = cutoff;
  ++list.builds;
}

void renumber_touching(NeighbourList& list, const std::vector<int>& new_index) {
  struct Pair {
    int i, j;
    Vec3 h, roll;  // the rolling spring does not flip: v_r = R_eff (w_i - w_j) x n keeps its sign
  };
  const bool rolling = list.rolling.size() == list.j.size() && !list.j.empty();
  std::vector<Pair> pairs;
  const int n = static_cast<int>(new_index.size());
  for (int i = 0; i + 1 < static_cast<int>(list.start.size()); ++i)
    for (int k = list.start[i]; k < list.start[i + 1]; ++k) {
      if (!list.touching[k]) continue;
      int a = new_index[i], b = new_index[list.j[k]];
      Vec3 h = list.history[k];
      if (a > b) std::swap(a, b), h = -h;  // the spring is of v_i - v_j: it flips with the pair
      pairs.push_back({a, b, h, rolling ? list.rolling[k] : Vec3::Zero()});
    }
  std::sort(pairs.begin(), pairs.end(),
            [](const Pair& p, const Pair& q) { return p.i != q.i ? p.i < q.i : p.j < q.j; });
  list.start.assign(n + 1, 0);
  list.j.clear(), list.history.clear(), list.touching.clear(), list.rolling.clear();
  for (const Pair& p : pairs) {
    ++list.start[p.i + 1];
    list.j.push_back(p.j), list.history.push_back(p.h), list.touching.push_back(1);
    if (rolling) list.rolling.push_back(p.roll);
  }
  for (int i = 0; i < n; ++i) list.start[i + 1] += list.start[i];
  list.x_ref.clear();
}

double max_displacement2(const NeighbourList& list, const Vec3* x, int n) {
  double m = 0;
  for (int i = 0; i < n; ++i) {
    const double d2 = (x[i] - list.x_ref[i]).squaredNorm();
    if (std::isnan(d2)) return d2;  // a NaN position forces a rebuild, which reports it
    m = std::max(m, d2);
  }
  return m;
}

}  // namespace magalign
