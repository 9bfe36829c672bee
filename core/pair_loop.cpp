#include "pair_loop.hpp"

namespace magalign {

// In an AVX2 clone where the CPU has one (as the dipole kernel): adds only, so both clones
// give the same bits.
MAGALIGN_TARGET_CLONES("avx2", "default") void accumulate_pairs(const PairBatch& b, int begin, RowSums& row,
                                                                Vec3* f, Vec3* t, double& energy) {
  for (int p = 0; p < b.n; ++p) {
    if (b.i[p] != row.i) {  // a new row: the last one's owner gets its sum
      if (row.i >= 0) f[row.i - begin] += row.f, t[row.i - begin] += row.t;
      row = {b.i[p], Vec3::Zero(), Vec3::Zero()};
    }
    const Vec3 force(b.fx[p], b.fy[p], b.fz[p]);
    row.f += force;
    f[b.at[p]] -= force;
    row.t += Vec3(b.tix[p], b.tiy[p], b.tiz[p]);
    t[b.at[p]] += Vec3(b.tjx[p], b.tjy[p], b.tjz[p]);
    energy += b.u[p];
  }
}

}  // namespace magalign
